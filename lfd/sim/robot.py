"""The robot arm + parallel gripper as a MuJoCo model, compiled from the URDF the kinematics read (MjSpec).

``robot_spec(robot_cfg)`` imports the robot's URDF (a built-in's packaged file unless ``robot.urdf``
names another) with its fixed links kept, then adds what a simulation needs and the URDF does not say:

- joint armature, viscous damping and Coulomb friction from the robot config: ``robot.armature``,
  ``robot.damping`` on every arm joint and ``robot.frictionloss`` per joint (see docs/robots.md for
  each built-in's values and where they come from);
- one torque motor per arm joint, ``ctrlrange`` = the robot's torque limits;
- arm link collision: each URDF collision cylinder becomes a capsule of the same radius and axis
  (the hemispherical ends stand for the actuator housings at the joints; the last link's ends at its
  joint only, so it does not reach into the tool), in the collision group ``ARM`` of
  ``lfd.world.scene``: it touches the table, the receptacle and the box, neither other links nor the
  gripper. The base link is fixed to the world and collides with nothing;
- a site ``tool`` at {E} on the flange and a site ``base`` at {S};
- ``truth`` (a ``lfd.world.robot_error.RobotTruth``): the simulated robot's errors. Its link-length
  errors are added to the position of every body of the chain from the base to the flange (each URDF
  joint origin), its friction and damping factors scale each joint's; in :func:`add_robot` its mass
  and centre-of-mass errors apply to every robot body with mass (arm links, then the gripper's bodies,
  in model order: :func:`dynamic_bodies`). The controller's own model (``truth=None``) stays nominal.

``add_robot(scene, task, T_W_S)`` attaches it to the task scene (``lfd.world.scene.build_scene``)
at the base pose T_W_S, names prefixed ``robot/``, and mounts the task's parallel gripper (the
same ``lfd.world.hand_held.add_gripper`` the hand-held demonstrations use, so the same geometry, coupled
fingers, force-limited) with {G} at the tool frame {E}; no gravity compensation on it (the
controller's bias term carries the gripper's weight like the arm's).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from lfd.geometry import matrix_to_quat
from lfd.kinematics.robot import RobotModel
from lfd.sim.actuators import add_lag
from lfd.world.hand_held import add_gripper
from lfd.world.scene import ARM, SOLIMP, SOLREF

PREFIX = "robot/"
GRIPPER_PREFIX = "rgrip"


def _urdf_for_mujoco(text: str) -> str:
    ext = '<mujoco><compiler fusestatic="false" discardvisual="false" strippath="false"/></mujoco>'
    i = text.find(">", text.find("<robot")) + 1
    if i <= 0:
        raise ValueError("not a URDF: no <robot> element")
    return text[:i] + "\n" + ext + text[i:]


def _capsule(geom, tool_end: bool) -> None:
    """A URDF collision cylinder -> capsule on the same axis; ``tool_end``: keep the flange-side end flat
    (the capsule is shortened by its radius there, so it does not poke into the tool)."""
    import mujoco

    r, h = float(geom.size[0]), float(geom.size[1])
    geom.type = mujoco.mjtGeom.mjGEOM_CAPSULE
    if tool_end and h > r / 2:
        # the cylinder's local +z end points away from the joint it hangs on? find it from pos: the
        # link frame origin is at the joint, the centre sits at pos, so the far end is the one away from 0
        q = np.asarray(geom.quat, float)
        w, x, y, z = q / np.linalg.norm(q)
        axis = np.array([2 * (x * z + w * y), 2 * (y * z - w * x), 1 - 2 * (x * x + y * y)])
        pos = np.asarray(geom.pos, float)
        far = 1.0 if axis @ pos >= 0 else -1.0
        shrink = r / 2
        geom.size = [r, h - shrink, 0.0]
        geom.pos = list(pos - far * axis * shrink)
    else:
        geom.size = [r, h, 0.0]


def chain_links(model: RobotModel) -> list[str]:
    """Child links of every joint from the base to the flange, base first (their origins are the
    link lengths ``link_dp`` perturbs)."""
    return [j.child for j in model.chain_joints]


def robot_spec(robot_cfg=None, truth=None):
    """MjSpec of the arm alone (no gripper), base_link at the world origin; ``truth``: the simulated
    robot's errors (its ``link_dp`` (n, 3) m moves the n joint origins of :func:`chain_links`; its friction
    and damping factors scale the joints'); None = the nominal robot."""
    import mujoco

    model = RobotModel(robot_cfg)
    cfg = model.cfg
    spec = mujoco.MjSpec.from_string(_urdf_for_mujoco(model.urdf_text))
    link_dp = None if truth is None else truth.link_dp
    if link_dp is not None:
        links = chain_links(model)
        dp = np.asarray(link_dp, float)
        if dp.shape != (len(links), 3):
            raise ValueError(f"link_dp: expected ({len(links)}, 3) for the chain {links}, got {dp.shape}")
        for name, d in zip(links, dp):
            body = spec.body(name)
            body.pos = list(np.asarray(body.pos, float) + d)
    spec.modelname = cfg.name
    spec.compiler.degree = False
    n = model.n
    f_scale = np.ones(n) if truth is None or truth.friction_scale is None else truth.friction_scale
    d_scale = np.ones(n) if truth is None or truth.damping_scale is None else truth.damping_scale
    last = max(i for i, j in enumerate(model.chain_joints) if j.type != "fixed")
    tool_side = {j.child for j in model.chain_joints[last:]}  # the last moving link and the flange
    for j in spec.joints:
        if j.name in model.joint_names:
            i = model.joint_names.index(j.name)
            j.armature = cfg.armature
            j.damping = [cfg.damping * float(d_scale[i]), 0.0, 0.0]  # mujoco 4: damping polynomial
            j.frictionloss = float(model.frictionloss[i]) * float(f_scale[i])
    for geom in list(spec.geoms):
        if geom.group != 0 or geom.contype == 0 or geom.parent.name == model.root_link:
            geom.contype = 0  # visual copies and the fixed base: no collisions
            geom.conaffinity = 0
            geom.group = 1
            continue
        _capsule(geom, tool_end=geom.parent.name in tool_side)
        geom.contype, geom.conaffinity = ARM
        geom.solref, geom.solimp = SOLREF, SOLIMP  # the one contact material of the scene
        geom.group = 3
        geom.rgba = [0.6, 0.6, 0.65, 0.0]  # invisible: the visual cylinder shows the link
    for name, tau in zip(model.joint_names, model.tau_max):
        a = spec.add_actuator(name=f"motor_{name}", target=name, trntype=mujoco.mjtTrn.mjTRN_JOINT)
        a.gainprm[0] = 1.0
        a.ctrllimited = mujoco.mjtLimited.mjLIMITED_TRUE
        a.ctrlrange = [-float(tau), float(tau)]
        if truth is not None:  # the simulated actuators' current loop (lfd.sim.actuators)
            add_lag(a, truth.torque_bandwidth_hz)
    spec.body(model.root_link).add_site(name="base", pos=[0, 0, 0], size=[0.005, 0, 0])
    T_F_E = model.T_F_E
    spec.body(cfg.tool_link).add_site(
        name="tool",
        pos=list(T_F_E[:3, 3]),
        quat=list(matrix_to_quat(T_F_E[:3, :3], "wxyz")),
        size=[0.004, 0, 0],
        rgba=[1, 0, 0, 1],
    )
    return spec


def add_robot(scene, task, T_W_S: np.ndarray, robot_cfg=None, markers=None, prefix: str = PREFIX, truth=None):
    """Attach arm + gripper to the scene spec with the base at T_W_S (``truth``: the simulated robot's
    errors, None = nominal); returns the GripperNames."""
    model = RobotModel(robot_cfg)
    child = robot_spec(robot_cfg, truth)
    T = np.asarray(T_W_S, float)
    frame = scene.worldbody.add_frame(pos=list(T[:3, 3]), quat=list(matrix_to_quat(T[:3, :3], "wxyz")))
    scene.attach(child, prefix=prefix, frame=frame)
    flange = scene.body(prefix + model.cfg.tool_link)
    T_F_E = model.T_F_E
    names = add_gripper(
        scene,
        flange,
        task,
        markers,
        prefix=GRIPPER_PREFIX,
        pos=tuple(T_F_E[:3, 3]),
        quat=tuple(matrix_to_quat(T_F_E[:3, :3], "wxyz")),
        gravcomp=False,
        marker_sites=False,
    )
    if truth is not None and truth.mass_scale is not None:
        bodies = dynamic_bodies(scene, prefix)
        if len(bodies) > len(truth.mass_scale):
            raise ValueError(
                f"robot_error: inertial errors drawn for {len(truth.mass_scale)} bodies, the robot has {len(bodies)}"
            )
        for body, f, dc in zip(bodies, truth.mass_scale, truth.com_dp):
            body.mass = body.mass * float(f)
            body.ipos = list(np.asarray(body.ipos, float) + dc)
            if np.isfinite(body.fullinertia[0]):
                body.fullinertia = list(np.asarray(body.fullinertia, float) * float(f))
            else:
                body.inertia = list(np.asarray(body.inertia, float) * float(f))
    return names


def dynamic_bodies(scene, prefix: str = PREFIX, gprefix: str = GRIPPER_PREFIX) -> list:
    """The robot's bodies with mass that move (arm links below the fixed base, then the gripper's), in
    model order: the bodies a ``RobotTruth``'s mass and centre-of-mass errors apply to, one each."""
    return [
        b
        for b in scene.bodies
        if (b.name.startswith(prefix) or b.name.startswith(gprefix)) and b.mass > 0 and not _is_fixed_root(b)
    ]


def _is_fixed_root(body) -> bool:
    """A body welded to the world (no joint between it and the world): its mass never loads a joint."""
    while body is not None and body.name != "world":
        if len(body.joints):
            return False
        body = body.parent
    return True


@dataclass
class RobotIndex:
    """Addresses of the robot in a compiled model (arm qpos/qvel/motors are contiguous)."""

    qpos: slice
    qvel: slice
    motors: slice
    gripper_act: int
    finger_qpos: np.ndarray  # (2,) qpos addresses of the finger joints (closing travel, m)
    tool_site: int
    base_site: int
    gripper_geoms: np.ndarray  # geoms of the gripper (pads, palm, links)
    open_width: float

    @classmethod
    def of(cls, m, task, prefix: str = PREFIX, gprefix: str = GRIPPER_PREFIX) -> RobotIndex:
        import mujoco

        def nid(kind, name):
            i = mujoco.mj_name2id(m, kind, name)
            if i < 0:
                raise ValueError(f"model has no {kind.name[6:].lower()} {name!r}")
            return i

        J = mujoco.mjtObj.mjOBJ_JOINT
        motor = prefix + "motor_"  # one motor per arm joint (robot_spec), in chain order
        aid = [
            a for a in range(m.nu) if (mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_ACTUATOR, a) or "").startswith(motor)
        ]
        if not aid:
            raise ValueError(f"model has no actuator {motor}*")
        jid = [nid(J, prefix + mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_ACTUATOR, a)[len(motor) :]) for a in aid]
        qadr, vadr = m.jnt_qposadr[jid], m.jnt_dofadr[jid]
        n = len(aid)
        if not (np.all(np.diff(qadr) == 1) and np.all(np.diff(vadr) == 1) and np.all(np.diff(aid) == 1)):
            raise ValueError("arm joints/motors are not contiguous in the model")
        fid = [nid(J, f"{gprefix}_f{k}") for k in (1, 2)]
        gbody = nid(mujoco.mjtObj.mjOBJ_BODY, gprefix)
        gbodies = {gbody} | {b for b in range(m.nbody) if m.body_parentid[b] == gbody}
        return cls(
            qpos=slice(int(qadr[0]), int(qadr[0]) + n),
            qvel=slice(int(vadr[0]), int(vadr[0]) + n),
            motors=slice(aid[0], aid[0] + n),
            gripper_act=nid(mujoco.mjtObj.mjOBJ_ACTUATOR, f"{gprefix}_grip"),
            finger_qpos=m.jnt_qposadr[fid].copy(),
            tool_site=nid(mujoco.mjtObj.mjOBJ_SITE, prefix + "tool"),
            base_site=nid(mujoco.mjtObj.mjOBJ_SITE, prefix + "base"),
            gripper_geoms=np.array([g for g in range(m.ngeom) if m.geom_bodyid[g] in gbodies]),
            open_width=float(task.gripper.open_width),
        )
