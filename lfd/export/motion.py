"""The exported motion starts and ends at rest and stays within the Gen3's joint limits.

The placement's q(t) begins and ends moving (a demonstration is cut out of a continuous motion):
a real trajectory controller would be handed a first point that already moves. The export
therefore wraps the plan in two quintic (minimum-jerk) segments:

* a lead-in of ``lead_in_s`` from the arm's current posture at rest to the plan's first point with
  the plan's own velocity and acceleration there;
* a lead-out of ``lead_out_s`` from the plan's last point and velocity to rest, carrying on along
  the last velocity for half the segment's length (the distance a smooth stop needs).

Joint velocity and acceleration of the whole motion are then checked against the robot's limits
(``robot.qd_max``: its URDF's by default; ``robot.qdd_max``: the acceleration limits its maker or
driver publishes, e.g. ros2_kortex's joint_limits.yaml for the Gen3; a robot without them gets no
acceleration check, said in the plan's notes). A plan over them is refused in one line that names
the joint, the time and the slow-down (``time_scale``) or lead-in that would fit.
"""

from __future__ import annotations

import math

import numpy as np

from lfd.errors import InputError

LIMIT_SLACK = 1e-9  # a plan exactly at a limit passes


def quintic(q0, v0, a0, q1, v1, a1, T: float, t: np.ndarray):
    """Positions, velocities and accelerations (len(t), n) of the quintic from (q0, v0, a0) at 0 to
    (q1, v1, a1) at T, on the times ``t`` (0 <= t <= T)."""
    q0, v0, a0, q1, v1, a1 = (np.asarray(x, float)[None] for x in (q0, v0, a0, q1, v1, a1))
    s = (np.asarray(t, float) / T)[:, None]
    # boundary conditions solved for the coefficients of s^3, s^4, s^5 (t = s T)
    d = q1 - q0 - v0 * T - a0 * T**2 / 2
    dv = (v1 - v0 - a0 * T) * T
    da = (a1 - a0) * T**2
    c3, c4, c5 = 10 * d - 4 * dv + da / 2, -15 * d + 7 * dv - da, 6 * d - 3 * dv + da / 2
    q = q0 + v0 * T * s + a0 * T**2 / 2 * s**2 + c3 * s**3 + c4 * s**4 + c5 * s**5
    qd = (v0 * T + a0 * T**2 * s + 3 * c3 * s**2 + 4 * c4 * s**3 + 5 * c5 * s**4) / T
    qdd = (a0 * T**2 + 6 * c3 * s + 12 * c4 * s**2 + 20 * c5 * s**3) / T**2
    return q, qd, qdd


def at_rest_motion(t, q, qd, q_start, lead_in_s: float, lead_out_s: float):
    """(t, q, qd, qdd, segment) of lead-in + plan + lead-out; ``t`` starts at 0 with the lead-in and the
    plan's samples keep their spacing; segment: 0 lead-in, 1 plan, 2 lead-out, per sample."""
    t = np.asarray(t, float) - t[0]
    qdd = np.gradient(qd, t, axis=0) if len(t) > 2 else np.zeros_like(qd)
    dt = float(np.median(np.diff(t))) if len(t) > 1 else 0.01
    n_in, n_out = max(2, int(np.ceil(lead_in_s / dt))), max(2, int(np.ceil(lead_out_s / dt)))
    t_in = np.linspace(0.0, lead_in_s, n_in + 1)[:-1]
    zero = np.zeros(q.shape[1])
    qi, qdi, qddi = quintic(q_start, zero, zero, q[0], qd[0], qdd[0], lead_in_s, t_in)
    t_out = np.linspace(0.0, lead_out_s, n_out + 1)[1:]
    q_rest = q[-1] + qd[-1] * lead_out_s / 2
    qo, qdo, qddo = quintic(q[-1], qd[-1], qdd[-1], q_rest, zero, zero, lead_out_s, t_out)
    qo[-1], qdo[-1], qddo[-1] = q_rest, zero, zero  # exactly at rest, not within round-off
    T_end = lead_in_s + t[-1]
    seg = np.concatenate([np.zeros(len(t_in), int), np.ones(len(t), int), np.full(len(t_out), 2)])
    return (
        np.concatenate([t_in, lead_in_s + t, T_end + t_out]),
        np.concatenate([qi, q, qo]),
        np.concatenate([qdi, qd, qdo]),
        np.concatenate([qddi, qdd, qddo]),
        seg,
    )


def check_limits(
    t, qd, qdd, segment, qd_max, qdd_max, joint_names, lead_in_s: float, lead_out_s: float, time_scale: float
) -> None:
    """Refuse (one line) a motion whose |qd| or |qdd| exceeds the robot's limits anywhere (``qdd_max``
    None: no acceleration check): the run's plan first (only a slow-down fixes it: the lead segments
    must meet its velocities), then the lead-in and the lead-out (a longer one fixes them)."""
    limits = (("velocity", qd, np.asarray(qd_max, float), 1, "rad/s"),)
    if qdd_max is not None:
        limits += (("acceleration", qdd, np.asarray(qdd_max, float), 2, "rad/s^2"),)
    for part in (1, 0, 2):
        rows = np.flatnonzero(segment == part)
        if rows.size == 0:
            continue
        # the factor that fits both: velocities scale with 1/s of a slow-down s, accelerations with 1/s^2
        ratios = [np.abs(x[rows]) / lim[None] for _, x, lim, _, _ in limits]
        need = max(float(r.max()) ** (1 / lim[3]) for r, lim in zip(ratios, limits))
        if need <= 1 + LIMIT_SLACK:
            continue
        first = next(i for i, r in enumerate(ratios) if r.max() > 1 + LIMIT_SLACK)
        what, x, lim, _, unit = limits[first]
        i, j = np.unravel_index(int(np.argmax(ratios[first])), ratios[first].shape)
        k = rows[i]
        up = lambda v: math.ceil(v * 100) / 100  # noqa: E731  (rounded up: the value it names fits)
        fix = {
            1: f"slow the plan down with --time-scale {up(time_scale * need):.2f} or more",
            0: f"give a longer --lead-in-s (at least {up(lead_in_s * need):.2f} s)",
            2: f"give a longer --lead-out-s (at least {up(lead_out_s * need):.2f} s)",
        }[part]
        raise InputError(
            f"joint {what} over the robot's limit: {joint_names[j]} reaches {abs(x[k, j]):.3g} {unit} "
            f"at t = {t[k]:.2f} s ({('lead-in', 'plan', 'lead-out')[part]}; limit {lim[j]:.4g} {unit}); "
            f"{fix}"
        )
