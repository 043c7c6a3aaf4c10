"""The loop a damping closes through the encoders: how much velocity damping the estimate can carry.

On an elastic joint the encoder reads the link angle + tau / k (``lfd.world.robot_error``). The velocity
estimate (``lfd.control.estimation``: backward difference, first-order low-pass) therefore differentiates
the applied torque, and a damping torque -D v feeds it back. Per joint, with the command applied one
control period later plus ``delay_steps`` (the Gen3's low-level delay) through a first-order lag, the
loop is, with z the one-period shift and a, b the filter's and the lag's coefficients:

    L(z) = (D / k) g(z),   g(z) = a / (1 - (1 - a) z^-1)  x  (1 - z^-1) / dt  x  z^-(1 + delay)
                                  x  b / (1 - (1 - b) z^-1)

It loses stability when D / k reaches ``loop_bound`` = 1 / |g| at the phase crossover (seconds; 6.7 ms
for the Gen3's 1 kHz loop, 25 Hz filter, 1 ms delay, 500 Hz lag). For a controller's joint-space damping
matrix D_q (a Cartesian one: J^T D_x J plus its null-space damping) the modes are the eigenvalues of
K^-1/2 D_q K^-1/2, so the *loop gain* is their largest over the bound.

The rule (docs/robots.md, "Tool damping and the velocity estimate"): keep the loop gain <= 1 / GAIN_MARGIN
(a 6 dB gain margin). Near the bound the encoders' noise is amplified and the torque-rate limit acts on
thousands of steps (measured, smoke plan, Gen3: loop gain 0.44 -> 12 rate-limited steps a trial, 0.49 -> 30,
0.70 -> 620, 0.91 -> 2,900, 1.12 -> 5,900); above 1 the law is refused at composition (it cannot be an
impedance).
"""

from __future__ import annotations

import math

import numpy as np

from lfd.control.gain_bounds import tool_jacobian

GAIN_MARGIN = 2.0


def loop_bound(dt: float, cutoff_hz: float, delay_steps: int = 0, bandwidth_hz: float = math.inf) -> float:
    """The damping over joint stiffness (s) at which the loop of the module docstring loses stability."""
    a = 1.0 - math.exp(-2.0 * math.pi * cutoff_hz * dt)
    b = 1.0 - math.exp(-2.0 * math.pi * bandwidth_hz * dt) if math.isfinite(bandwidth_hz) else 1.0
    w = np.linspace(1e-4, math.pi, 20001)
    zi = np.exp(-1j * w)
    g = a / (1 - (1 - a) * zi) * (1 - zi) / dt * zi ** (1 + int(delay_steps)) * b / (1 - (1 - b) * zi)
    im, re = g.imag, g.real
    i = np.flatnonzero(np.sign(im[:-1]) != np.sign(im[1:]))  # phase crossovers (g real there)
    s = im[i] / (im[i] - im[i + 1])
    re_x = re[i] + s * (re[i + 1] - re[i])
    re_x = np.append(re_x[re_x < 0], re[-1] if abs(im[-1]) < 1e-9 * abs(re[-1]) and re[-1] < 0 else np.nan)
    return float(1.0 / np.nanmax(-re_x)) if np.isfinite(re_x).any() else math.inf


def joint_damping(section: dict, tool_gains: dict, robot, J: np.ndarray) -> np.ndarray | None:
    """The (n, n) damping a controller applies to the velocity estimate at a posture with tool Jacobian ``J``
    (6, n): diag(D) for a joint law (``damping``; null: the robot's nominal), J^T D_x J + N D_null N for a
    Cartesian one (its tool dampings from ``tool_gains``, N the null-space projector); None for a law that
    names neither (a plugin's: not checked)."""
    tool = {axis: v for axis, kind, v in tool_gains.values() if kind == "damping"}
    if tool:
        Dx = np.diag([tool.get("pos", 0.0)] * 3 + [tool.get("rot", 0.0)] * 3)
        Dn = section.get("null_damping")
        Dn = np.broadcast_to(np.asarray(robot.null_damping if Dn is None else Dn, float), (robot.n,))
        N = np.eye(robot.n) - J.T @ np.linalg.solve(J @ J.T + 1e-6 * np.eye(6), J)
        return J.T @ Dx @ J + N @ np.diag(Dn) @ N
    if "damping" in section:
        D = section["damping"]
        return np.diag(np.broadcast_to(np.asarray(robot.impedance_damping if D is None else D, float), (robot.n,)))
    return None


def loop_gain(D: np.ndarray, stiffness: np.ndarray, bound: float) -> tuple[float, int]:
    """(the largest mode of K^-1/2 D K^-1/2 over ``bound``, the joint that mode moves most); a rigid joint
    (k = inf) closes no loop."""
    s = 1.0 / np.sqrt(np.asarray(stiffness, float))
    lam, vec = np.linalg.eigh(s[:, None] * (0.5 * (D + D.T)) * s[None, :])
    return float(lam[-1] / bound), int(np.argmax(np.abs(vec[:, -1])))


def settings(cfg, robot) -> tuple[np.ndarray, float]:
    """(the joints' stiffness (n,), the loop's bound) of a composed config and its built robot: the robot's
    large and small actuators (``lfd.world.robot_error.joint_stiffness``), the controller's filter, the
    replay's period and the low-level loop's delay and lag."""
    from lfd.world.robot_error import joint_stiffness, large_actuators

    err, dt = cfg.robot_error, cfg.replay.timestep
    k = joint_stiffness(err, large_actuators(robot.tau_max))
    bound = loop_bound(
        dt, cfg.controller.velocity_filter_hz, int(round(err.torque_delay_s / dt)), err.torque_bandwidth_hz
    )
    return k, bound


def loop_gain_along(cfg, robot, q: np.ndarray, every: int = 1) -> tuple[float, int, int]:
    """(the largest loop gain over the postures ``q`` (T, n) taken every ``every``-th, its sample, its joint)
    of the composed config's controller; (nan, -1, -1) for a law :func:`joint_damping` does not know."""
    c = cfg.controller
    k, bound = settings(cfg, robot)
    worst = (float("nan"), -1, -1)
    for i in range(0, len(q), every):
        D = joint_damping(c.model_dump(), c.tool_gains(), robot, tool_jacobian(robot, q[i]))
        if D is None:
            return worst
        g, j = loop_gain(D, k, bound)
        if not g <= worst[0]:
            worst = (g, i, j)
    return worst


def loop_error(cfg, robot) -> str | None:
    """Why the controller's damping cannot be an impedance on this robot (loop gain > 1 at its home
    posture: the loop of the module docstring is unstable), in one line; None when it can."""
    g, _, j = loop_gain_along(cfg, robot, np.asarray(robot.home, float)[None])
    if not g > 1.0:
        return None
    c, err = cfg.controller, cfg.robot_error
    return (
        f"controller {c.name}: its damping closes an unstable loop through the encoders' velocity estimate on "
        f"joint {robot.joint_names[j]} (loop gain {g:.2f} at the home posture, expected <= 1; rule: "
        f"<= {1 / GAIN_MARGIN:g}; robot_error.joint_stiffness_Nm_rad={list(err.joint_stiffness_Nm_rad)}, "
        f"controller.velocity_filter_hz={c.velocity_filter_hz:g}): lower the damping or the filter's cutoff "
        "(docs/robots.md)"
    )
