"""The task scene in MuJoCo, built in code (one source for demonstrations and replay).

    spec = build_scene(task, markers)          # table, the fixed part on its F/T sensor, the held part; no gripper
    names = add_hand(spec, task, markers)      # lfd.world.hand_held; demos: a hand pulls the gripper through springs
    names = add_gripper(spec, parent, task, markers, pos=..., quat=...)   # replay: on the robot's flange
    model = spec.compile()

What is in it (frames: lfd/world/task.py); the parts' geometry is the task's (kind ``task``,
``lfd.world.tasks``: ``add_fixed_part`` / ``add_held_part``), the bodies, sites and sensors are these:
- ``receptacle``: the fixed part, a static body at T_W_R. Its site ``R`` is {R}; the 6-axis F/T
  sensor is the pair of sensors ``ft_force`` / ``ft_torque`` on that site. They read the support
  reaction on the fixed part in {R}, its own weight included: the wrench the held part puts on {R}
  is -(reading - reading at rest).
- ``box``: the held part, a free body (joint ``box_free``) whose frame is {B} (centre of the bottom
  face), site ``B``; its first geom is ``box_geom``.
- receptacle marker sites ``marker_<name>`` at the positions of ``markers.receptacle`` in {R}.
- the gripper (``lfd.world.hand_held.add_gripper``): body frame = {G}, site ``<prefix>_G``; two finger bodies with slide
  joints coupled by an equality (they move symmetrically, so the grasp centres the part along x);
  one position actuator ``<prefix>_grip`` (ctrl = closing travel of each finger in m, force-limited to
  ``gripper.grip_force``, so commanding past the contact squeezes with that force); marker sites
  ``marker_<name>`` for ``markers.gripper`` (in {G}) and the two finger markers.

Physics: one contact world for the demonstrations and the replay. The contacts are a material:
geom solref (CONTACT_TIMECONST = 1 ms, damping ratio 1), solimp (0.99, 0.999, 0.0005), condim 4,
margin 0, the same whatever step integrates them (MuJoCo keeps a time-constant solref as given while
the step is at most half of it; a coarser step is refused, ``check_step``). Both worlds step at
TIMESTEP = 0.5 ms (the demonstrations' synthetic person and the replay's physics), implicitfast,
elliptic cones, impratio 10, Newton solver. A soft contact penetrates in proportion to the force it
carries and inversely to the effective mass, and a landing sinks by about its speed x the step
before the contact acts: the replay and demos summaries report the measured penetration per
contact pair (docs/concepts.md, "One contact world").

Collision groups (contype / conaffinity bits): the environment (floor, table, fixed and held part)
``ENV``; the gripper ``GRIPPER`` (touches the environment, not the arm it hangs on); the arm links
``ARM`` (touch the environment only: neither each other nor the gripper).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from lfd.geometry import matrix_to_quat
from lfd.world.markers import Layout, resolve_layout

CONTACT_TIMECONST = 0.001  # s: the contacts' stiffness and damping (solref's time constant), physical
SOLREF = (CONTACT_TIMECONST, 1.0)
TIMESTEP = CONTACT_TIMECONST / 2  # the physics step of both worlds: the coarsest that keeps SOLREF as given
SOLIMP = (0.99, 0.999, 0.0005, 0.5, 2.0)
CONDIM = 4
# (contype, conaffinity): a pair collides if a.contype & b.conaffinity or b.contype & a.conaffinity
ENV = (1, 3)
GRIPPER = (1, 1)
ARM = (2, 0)
GRAVITY = 9.81

# collision groups: 1 = everything solid; visual-only geoms use contype = conaffinity = 0
_RGBA = {
    "table": (0.55, 0.42, 0.30, 1),
    "receptacle": (0.25, 0.45, 0.75, 1),
    "chamfer": (0.35, 0.55, 0.85, 1),
    "box": (0.90, 0.55, 0.15, 1),
    "gripper": (0.30, 0.30, 0.32, 1),
    "pad": (0.10, 0.10, 0.10, 1),
    "handle": (0.20, 0.20, 0.22, 1),
    "sensor": (0.6, 0.6, 0.6, 1),
    "marker": (0.95, 0.95, 0.95, 1),
}


def _quat_yaw(yaw: float) -> list[float]:
    return [float(np.cos(yaw / 2)), 0.0, 0.0, float(np.sin(yaw / 2))]  # wxyz


def _quat_axis(axis: str, a: float) -> list[float]:
    q = [float(np.cos(a / 2)), 0.0, 0.0, 0.0]
    q["xyz".index(axis) + 1] = float(np.sin(a / 2))
    return q


def T_W_R(task) -> np.ndarray:
    """Pose of {R} in {W} (4, 4)."""
    c, s = np.cos(task.yaw_W_R), np.sin(task.yaw_W_R)
    T = np.eye(4)
    T[:3, :3] = [[c, -s, 0], [s, c, 0], [0, 0, 1]]
    T[:3, 3] = task.p_W_R
    return T


def box_rest_z_R(task) -> float:
    """z of {B} in {R} when the held part stands on the table."""
    return task.rest_z_R


def _solid(geom, friction: float, rgba, group: tuple[int, int] = ENV) -> None:
    geom.contype, geom.conaffinity = group
    geom.condim = CONDIM
    geom.solref = SOLREF
    geom.solimp = SOLIMP
    geom.margin = 0.0
    geom.friction = [friction, 0.005, 0.0001]
    geom.rgba = rgba


def _visual(geom, rgba) -> None:
    geom.contype = 0
    geom.conaffinity = 0
    geom.group = 1
    geom.mass = 0.0
    geom.density = 0.0
    geom.rgba = rgba


def _box(body, name: str, pos, half, quat=None):
    import mujoco

    g = body.add_geom(name=name, type=mujoco.mjtGeom.mjGEOM_BOX, pos=list(map(float, pos)), size=list(map(float, half)))
    if quat is not None:
        g.quat = quat
    return g


def _set_inertia(body, mass: float, com, half_extents) -> None:
    """Explicit inertial: a solid box of ``half_extents`` about ``com``."""
    a, b, c = (2 * np.asarray(half_extents, float)) ** 2
    body.explicitinertial = True
    body.mass = float(mass)
    body.ipos = list(map(float, com))
    body.inertia = [mass * (b + c) / 12, mass * (a + c) / 12, mass * (a + b) / 12]


def check_step(dt: float, where: str) -> None:
    """One line if a physics step ``dt`` would change the contact material (MuJoCo stiffens nothing but
    softens a time constant below two steps to two steps)."""
    if dt > CONTACT_TIMECONST / 2 * (1 + 1e-9):
        from lfd.errors import InputError

        raise InputError(
            f"{where}: physics step {dt * 1e3:g} ms is coarser than half the contacts' time constant "
            f"({CONTACT_TIMECONST * 1e3:g} ms): the contacts would be softer than the demonstrations'; "
            f"use a step <= {CONTACT_TIMECONST / 2 * 1e3:g} ms"
        )


def set_physics(spec) -> None:
    """The solver settings that hold a 1 mm clearance insertion."""
    import mujoco

    spec.option.timestep = TIMESTEP
    spec.option.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    spec.option.cone = mujoco.mjtCone.mjCONE_ELLIPTIC
    spec.option.impratio = 10.0
    spec.option.gravity = [0.0, 0.0, -GRAVITY]


def build_scene(task, markers: Any = None, *, box: bool = True):
    """A robot-free ``mujoco.MjSpec``: floor, table, the fixed part on its F/T sensor, the held part.

    ``markers``: the ``markers`` section (or None for the default layout); its receptacle markers
    become sites ``marker_<name>``. Add a gripper with :func:`add_hand` or :func:`add_gripper`.
    """
    import mujoco

    layout = markers if isinstance(markers, Layout) else resolve_layout(markers)
    spec = mujoco.MjSpec()
    spec.modelname = "lfd_task"
    set_physics(spec)
    task.physics(spec)
    spec.compiler.degree = False
    spec.visual.global_.offwidth = 1280
    spec.visual.global_.offheight = 960
    spec.visual.headlight.ambient = [0.35, 0.35, 0.35]
    wb = spec.worldbody
    wb.add_light(name="sun", pos=[0.5, -0.5, 2.5], dir=[-0.2, 0.2, -1.0])
    floor = wb.add_geom(name="floor", type=mujoco.mjtGeom.mjGEOM_PLANE, size=[3, 3, 0.05])
    _solid(floor, 1.0, (0.8, 0.8, 0.8, 1))

    p_R = np.asarray(task.p_W_R, float)
    T = T_W_R(task)
    # table: covers the fixed part and the held part's start region
    bx, by, _ = task.part_start
    p_start_W = T[:3, :3] @ np.array([bx, by, 0.0]) + p_R
    lo = np.minimum(p_start_W[:2], p_R[:2]) - 0.25
    hi = np.maximum(p_start_W[:2], p_R[:2]) + 0.25
    c = (lo + hi) / 2
    h = (hi - lo) / 2
    table = _box(wb, "table", [c[0], c[1], task.table_height / 2], [h[0], h[1], task.table_height / 2])
    _solid(table, task.friction, _RGBA["table"])

    # F/T sensor body (visual, static): from the table top to the receptacle's floor plate
    sensor_h = p_R[2] - task.below_R - task.table_height
    s = wb.add_geom(
        name="ft_sensor_body",
        type=mujoco.mjtGeom.mjGEOM_CYLINDER,
        pos=[p_R[0], p_R[1], task.table_height + sensor_h / 2],
        size=[0.03, sensor_h / 2, 0],
    )
    _visual(s, _RGBA["sensor"])

    # the fixed part: static body at {R}, its geometry the task's
    rec = wb.add_body(name="receptacle", pos=list(map(float, p_R)), quat=_quat_yaw(task.yaw_W_R))
    task.add_fixed_part(rec)
    rec.add_site(name="R", pos=[0, 0, 0], size=[0.004, 0, 0], rgba=(1, 0, 0, 0.5))
    spec.add_sensor(name="ft_force", type=mujoco.mjtSensor.mjSENS_FORCE, objtype=mujoco.mjtObj.mjOBJ_SITE, objname="R")
    spec.add_sensor(
        name="ft_torque", type=mujoco.mjtSensor.mjSENS_TORQUE, objtype=mujoco.mjtObj.mjOBJ_SITE, objname="R"
    )
    for name, pt in layout.receptacle.items():
        rec.add_site(name=f"marker_{name}", pos=list(map(float, pt)), size=[0.006, 0, 0], rgba=_RGBA["marker"])
        # a visual post from the table top to the marker
        base = np.array([pt[0], pt[1], task.table_height - p_R[2]])
        if np.linalg.norm(pt - base) > 1e-6:
            g = rec.add_geom(
                name=f"post_{name}",
                type=mujoco.mjtGeom.mjGEOM_CAPSULE,
                size=[0.002, 0, 0],
                fromto=[*map(float, base), *map(float, pt)],
            )
            _visual(g, _RGBA["handle"])

    if box:  # the held part: a free body whose frame is {B}, its geometry the task's
        z0 = box_rest_z_R(task)
        p_B_W = T[:3, :3] @ np.array([bx, by, z0]) + p_R
        bb = wb.add_body(name="box", pos=list(map(float, p_B_W)), quat=_quat_yaw(task.yaw_W_R + task.part_start[2]))
        bb.add_freejoint(name="box_free")
        task.add_held_part(bb)
        bb.add_site(name="B", pos=[0, 0, 0], size=[0.003, 0, 0], rgba=(0, 1, 0, 0.5))

    # overview camera: from the front right, looking at the receptacle with the box start in view
    target = p_R + np.array([0.0, 0.0, 0.04]) + 0.25 * (p_start_W - p_R) * np.array([1, 1, 0])
    eye = target + np.array([0.30, -0.50, 0.30])
    spec.worldbody.add_camera(name="overview", pos=[float(v) for v in eye], quat=_look_at_quat(eye, target))
    return spec


def _quat_mul(a, b) -> list[float]:
    w1, x1, y1, z1 = a
    w2, x2, y2, z2 = b
    return [
        w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2,
        w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2,
        w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2,
        w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2,
    ]


def _look_at_quat(eye: np.ndarray, target: np.ndarray) -> list[float]:
    """Camera quaternion (wxyz): MuJoCo cameras look along -z with y up."""
    f = target - eye
    f = f / np.linalg.norm(f)
    z = -f
    x = np.cross([0.0, 0.0, 1.0], z)
    x /= np.linalg.norm(x)
    y = np.cross(z, x)
    return [float(v) for v in matrix_to_quat(np.stack([x, y, z], axis=1), order="wxyz")]
