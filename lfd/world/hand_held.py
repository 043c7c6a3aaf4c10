"""The hand-held bodies of the scene (``lfd.world.scene`` builds the rest): the parallel-jaw gripper,
whose body frame is {G}, with its fingers, pads, markers and grip actuator, and the person's hand, a
mocap-driven body that holds the gripper (``add_hand``, ``hand_ctrl``, ``hand_pose``).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from lfd.geometry import matrix_to_quat, rot_x, rot_y, rot_z
from lfd.world.markers import FINGER_MARKER_HEIGHT, Layout, resolve_layout
from lfd.world.scene import _RGBA, GRIPPER, T_W_R, _box, _set_inertia, _solid, _visual, box_rest_z_R


@dataclass(frozen=True)
class GripperNames:
    body: str  # body whose frame is {G}
    site: str  # site at {G}
    finger_joints: tuple[str, str]
    grip_actuator: str  # ctrl: closing travel of each finger, m
    finger_travel: float  # joint range upper bound, m (0 = fully open)


def add_gripper(
    spec,
    parent,
    task,
    markers: Any = None,
    *,
    prefix: str = "gripper",
    pos=(0.0, 0.0, 0.0),
    quat=(1.0, 0.0, 0.0, 0.0),
    gravcomp: bool = True,
    marker_sites: bool = True,
) -> GripperNames:
    """Add the parallel-jaw gripper under ``parent`` (an MjsBody); its body frame is {G}.

    ``pos``/``quat`` (wxyz) place {G} in the parent's frame. The fingers close along x of {G};
    finger distance d_G = open_width - 2 * q_finger.
    """
    import mujoco

    g = task.gripper
    layout = markers if isinstance(markers, Layout) else resolve_layout(markers)
    body = parent.add_body(name=prefix, pos=list(map(float, pos)), quat=list(map(float, quat)))
    body.gravcomp = 1.0 if gravcomp else 0.0
    body.add_site(name=f"{prefix}_G", pos=[0, 0, 0], size=[0.003, 0, 0], rgba=(0, 0, 1, 0.5))
    half_x = g.open_width / 2 + g.pad_thickness + 0.006
    palm = _box(body, f"{prefix}_palm", [0, 0, -(g.palm_gap + 0.01)], [half_x, 0.02, 0.01])
    _solid(palm, g.friction, _RGBA["gripper"], GRIPPER)
    top = g.palm_gap + 0.02
    length = 0.20 - top
    handle = body.add_geom(
        name=f"{prefix}_handle",
        type=mujoco.mjtGeom.mjGEOM_CYLINDER,
        pos=[0, 0, -(top + length / 2)],
        size=[0.014, length / 2, 0],
    )
    _visual(handle, _RGBA["handle"])
    _set_inertia(body, g.palm_mass, [0, 0, -(top + length / 3)], [half_x * 0.7, 0.03, (length + 0.02) / 2])
    if marker_sites:
        for name, pt in layout.gripper.items():
            body.add_site(name=f"marker_{name}", pos=list(map(float, pt)), size=[0.006, 0, 0], rgba=_RGBA["marker"])
            axis = np.array([0.0, 0.0, pt[2]])
            if np.linalg.norm(pt - axis) > 1e-6:
                st = body.add_geom(
                    name=f"{prefix}_stem_{name}",
                    type=mujoco.mjtGeom.mjGEOM_CAPSULE,
                    size=[0.002, 0, 0],
                    fromto=[*map(float, axis), *map(float, pt)],
                )
                _visual(st, _RGBA["handle"])
    travel = (g.open_width - 0.01) / 2
    joints = []
    for k, sign in ((1, 1.0), (2, -1.0)):
        fb = body.add_body(name=f"{prefix}_finger{k}", pos=[sign * g.open_width / 2, 0, 0])
        fb.gravcomp = body.gravcomp
        j = fb.add_joint(
            name=f"{prefix}_f{k}",
            type=mujoco.mjtJoint.mjJNT_SLIDE,
            axis=[-sign, 0, 0],
            range=[0.0, travel],
            damping=2.0,
            armature=0.01,
        )
        j.limited = mujoco.mjtLimited.mjLIMITED_TRUE
        joints.append(j.name)
        pad = _box(
            fb,
            f"{prefix}_pad{k}",
            [sign * g.pad_thickness / 2, 0, 0],
            [g.pad_thickness / 2, g.pad_width / 2, g.pad_height / 2],
        )
        _solid(pad, g.friction, _RGBA["pad"], GRIPPER)
        link_h = (g.palm_gap - g.pad_height / 2) / 2
        link = _box(
            fb,
            f"{prefix}_link{k}",
            [sign * (g.pad_thickness / 2 + 0.001), 0, -(g.pad_height / 2 + link_h)],
            [g.pad_thickness / 2, g.pad_width / 2 * 0.8, link_h],
        )
        _solid(link, g.friction, _RGBA["gripper"], GRIPPER)
        _set_inertia(
            fb,
            g.finger_mass,
            [sign * g.pad_thickness / 2, 0, -g.palm_gap / 3],
            [g.pad_thickness / 2, g.pad_width / 2, g.palm_gap / 2],
        )
        if marker_sites:
            fname = layout.fingers[k - 1]
            fb.add_site(
                name=f"marker_{fname}",
                pos=[sign * layout.finger_marker_offset / 2, 0, -FINGER_MARKER_HEIGHT],
                size=[0.005, 0, 0],
                rgba=_RGBA["marker"],
            )
    spec.add_equality(
        name=f"{prefix}_coupling",
        type=mujoco.mjtEq.mjEQ_JOINT,
        name1=joints[1],
        name2=joints[0],
        data=[0, 1, 0, 0, 0] + [0] * 7,
        solref=[0.002, 1.0],
    )
    act = spec.add_actuator(name=f"{prefix}_grip", target=joints[0], trntype=mujoco.mjtTrn.mjTRN_JOINT)
    act.set_to_position(kp=g.finger_kp, kv=40.0)
    act.forcelimited = mujoco.mjtLimited.mjLIMITED_TRUE
    act.forcerange = [-g.grip_force, g.grip_force]
    act.ctrllimited = mujoco.mjtLimited.mjLIMITED_TRUE
    act.ctrlrange = [0.0, travel]
    return GripperNames(body.name, f"{prefix}_G", (joints[0], joints[1]), act.name, travel)


@dataclass(frozen=True)
class HandNames:
    joints: tuple[str, ...]  # x y z (slides, world axes) then yaw pitch roll (hinges, ZYX)
    actuators: tuple[str, ...]
    p0: tuple[float, float, float]  # {G} at zero joint positions
    gripper: GripperNames


# {G} = hand frame rotated 180 deg about x: grasping from above, z of {G} points down
R_HAND_G = np.diag([1.0, -1.0, -1.0])


def add_hand(
    spec,
    task,
    markers: Any = None,
    *,
    p0=None,
    stiffness: float = 300.0,
    damping: float = 22.0,
    rot_stiffness: float = 8.0,
    rot_damping: float = 0.25,
    hand_mass: float = 0.4,
    hand_inertia: float = 2e-3,
) -> HandNames:
    """A person's hand: the gripper hangs on six position servos (spring-dampers) from a hand target.

    The hand body carries slide joints x, y, z (world axes) and hinges yaw, pitch, roll (Z-Y-X,
    about {G}'s origin). Each has a position actuator: ctrl = the hand's target, force =
    stiffness * (target - q) - damping * qdot, so the gripper follows the hand compliantly.
    ``hand_mass``/``hand_inertia`` are the arm's reflected inertia (joint armature). Use
    :func:`hand_ctrl` to turn target poses T_W_G into ctrl.
    """
    import mujoco

    if p0 is None:
        T = T_W_R(task)
        bx, by, _ = task.part_start
        p0 = T[:3, :3] @ np.array([bx, by, box_rest_z_R(task) + task.grasp_height + 0.15]) + T[:3, 3]
    p0 = tuple(float(v) for v in p0)
    hand = spec.worldbody.add_body(name="hand", pos=list(p0))
    hand.gravcomp = 1.0
    _set_inertia(hand, 0.01, [0, 0, 0], [0.01, 0.01, 0.01])
    names = []
    for ax, vec in (("x", [1, 0, 0]), ("y", [0, 1, 0]), ("z", [0, 0, 1])):
        j = hand.add_joint(name=f"hand_{ax}", type=mujoco.mjtJoint.mjJNT_SLIDE, axis=vec, armature=hand_mass)
        names.append(j.name)
    for ax, vec in (("yaw", [0, 0, 1]), ("pitch", [0, 1, 0]), ("roll", [1, 0, 0])):
        j = hand.add_joint(name=f"hand_{ax}", type=mujoco.mjtJoint.mjJNT_HINGE, axis=vec, armature=hand_inertia)
        names.append(j.name)
    acts = []
    for i, jn in enumerate(names):
        a = spec.add_actuator(name=f"act_{jn}", target=jn, trntype=mujoco.mjtTrn.mjTRN_JOINT)
        a.set_to_position(kp=stiffness if i < 3 else rot_stiffness, kv=damping if i < 3 else rot_damping)
        acts.append(a.name)
    q = [float(v) for v in matrix_to_quat(R_HAND_G, order="wxyz")]
    gnames = add_gripper(spec, hand, task, markers, prefix="gripper", quat=q)
    return HandNames(tuple(names), tuple(acts), p0, gnames)


def hand_ctrl(T_W_G: np.ndarray, p0) -> np.ndarray:
    """(..., 4, 4) target poses of {G} in {W} -> (..., 6) hand servo targets [x y z yaw pitch roll]."""
    T_W_G = np.asarray(T_W_G, float)
    R_h = T_W_G[..., :3, :3] @ R_HAND_G.T  # R_W_hand = Rz(yaw) Ry(pitch) Rx(roll)
    yaw = np.arctan2(R_h[..., 1, 0], R_h[..., 0, 0])
    pitch = -np.arcsin(np.clip(R_h[..., 2, 0], -1, 1))
    roll = np.arctan2(R_h[..., 2, 1], R_h[..., 2, 2])
    p = T_W_G[..., :3, 3] - np.asarray(p0, float)
    return np.concatenate([p, np.stack([yaw, pitch, roll], -1)], -1)


def hand_pose(q6: np.ndarray, p0) -> np.ndarray:
    """Inverse of :func:`hand_ctrl`: (..., 6) -> T_W_G (..., 4, 4)."""
    q6 = np.asarray(q6, float)
    T = np.zeros(q6.shape[:-1] + (4, 4))
    T[..., :3, :3] = rot_z(q6[..., 3]) @ rot_y(q6[..., 4]) @ rot_x(q6[..., 5]) @ R_HAND_G
    T[..., :3, 3] = q6[..., :3] + np.asarray(p0, float)
    T[..., 3, 3] = 1
    return T
