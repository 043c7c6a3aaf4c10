"""The gains a robot can apply: a controller's gain whose torque at a tiny error alone exceeds a joint's
torque limit is refused at validation (one line naming the key, the joint and the bound). The torque filter
would clip such a law at every step: a bang-bang law, not an impedance (docs/safety.md).

- Per-joint gains (``stiffness``, ``damping``, the null-space ones): K_i or D_i above tau_max_i /
  SATURATING_ERROR (1 mrad, 1 mrad/s).
- Tool-point gains of the Cartesian controllers (N/m, N m/rad and their dampings): mapped through the
  controller model's Jacobian at the robot's home posture, tau_j = ||J_j|| K e for an error e of
  SATURATING_ERROR (1 mm, 1 mrad, per second for a damping) in its worst direction (||J_j||: joint j's
  column of the linear or the angular block). The bound is the home posture's: elsewhere the levers differ
  by a factor of order one, so it refuses gains that are wrong by orders of magnitude (the built-in
  controllers' are 10x or more inside it: docs/safety.md), not a posture the task may reach.
"""

from __future__ import annotations

import numpy as np

# null = the robot's nominal gains (``lfd.kinematics.robot.RobotModel``)
ROBOT_GAINS = {"stiffness": "stiffness", "damping": "impedance_damping", "null_damping": "null_damping"}
SATURATING_ERROR = 1e-3
BOUNDED_GAINS = {  # key: (the error's unit, the gain's unit)
    "stiffness": ("rad", "N m/rad"),
    "damping": ("rad/s", "N m s/rad"),
    "null_stiffness": ("rad", "N m/rad"),
    "null_damping": ("rad/s", "N m s/rad"),
}
# a tool-point gain's block of the Jacobian (0: linear, 1: angular), its error's unit and its own unit
TOOL_UNITS = {
    ("pos", "stiffness"): (0, "m", "N/m"),
    ("pos", "damping"): (0, "m/s", "N s/m"),
    ("rot", "stiffness"): (1, "rad", "N m/rad"),
    ("rot", "damping"): (1, "rad/s", "N m s/rad"),
}


def gain_bound_error(section: dict, robot) -> str | None:
    """Why a controller section's per-joint gains (null: the robot's nominal ones) exceed what the robot can
    apply: K or D above robot.tau_max / SATURATING_ERROR on some joint; None when they do not. Lists of
    another length than the robot's are left to ``with_robot_gains``, which names the count."""
    for key, (err_unit, unit) in BOUNDED_GAINS.items():
        v, where, note = section.get(key), key, ""
        if v is None and key in ROBOT_GAINS:
            v, where, note = getattr(robot, ROBOT_GAINS[key]).tolist(), f"robot.{ROBOT_GAINS[key]}", f" ({key}: null)"
        if not isinstance(v, (list, tuple)) or len(v) not in (1, robot.n):
            continue
        gain = np.broadcast_to(np.asarray(v, float), (robot.n,))
        bound = robot.tau_max / SATURATING_ERROR
        over = ~(gain <= bound)
        if over.any():
            i = int(np.argmax(over))
            return (
                f"{where}={gain[i]:g} on joint {robot.joint_names[i]}{note}: expected at most {bound[i]:g} {unit}, "
                f"the gain that asks for the joint's torque limit (robot.tau_max={robot.tau_max[i]:g} N m) at a "
                f"{SATURATING_ERROR:g} {err_unit} error: the {robot.cfg.name} cannot apply more"
            )
    return None


def tool_jacobian(robot, q) -> np.ndarray:
    """(6, n) geometric Jacobian of the tool point {E} in {S} at joint angles ``q``, rows [v; w] (NumPy, from
    the model's joint frames: no torch at validation)."""
    T = np.eye(4)
    z, o = [], []
    for T_origin, qi in zip(robot.joint_origins, q):
        T = T @ T_origin  # the joint's frame, its axis on z
        z.append(T[:3, 2].copy())
        o.append(T[:3, 3].copy())
        c, s = np.cos(qi), np.sin(qi)
        T = T @ np.array([[c, -s, 0, 0], [s, c, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]])
    p_E = (T @ robot.T_last_F @ robot.T_F_E)[:3, 3]
    z, o = np.array(z), np.array(o)
    return np.vstack([np.cross(z, p_E - o).T, z.T])


def home_jacobian(robot) -> np.ndarray:
    """:func:`tool_jacobian` at ``robot.home``."""
    return tool_jacobian(robot, robot.home)


def tool_gain_error(gains: dict[str, tuple[str, str, float]], robot) -> str | None:
    """Why a tool-point gain asks for more than a joint's torque limit at home (module docstring); ``gains``:
    key -> (``"pos"``/``"rot"``, ``"stiffness"``/``"damping"``, value). None when every gain fits."""
    J = home_jacobian(robot)
    lever = np.stack([np.linalg.norm(J[:3], axis=0), np.linalg.norm(J[3:], axis=0)])  # (2, n): m, and 1
    for key, (axis, kind, value) in gains.items():
        block, err_unit, unit = TOOL_UNITS[(axis, kind)]
        with np.errstate(divide="ignore"):
            bound = robot.tau_max / (SATURATING_ERROR * lever[block])  # inf where the joint has no lever
        i = int(np.argmin(bound))
        if not value <= bound[i]:
            return (
                f"{key}={value:g}: expected at most {bound[i]:g} {unit}, the gain that asks for joint "
                f"{robot.joint_names[i]}'s torque limit (robot.tau_max={robot.tau_max[i]:g} N m) at a "
                f"{SATURATING_ERROR:g} {err_unit} error of the tool point at the home posture: the "
                f"{robot.cfg.name} cannot apply more"
            )
    return None
