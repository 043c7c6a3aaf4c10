"""Synthetic pick-and-insert pose trajectories in {R} for tests and benchmarks of the statistics.

Not the project's synthetic world (that one simulates markers, lfd demos): this makes
``PoseTrajectory`` lists directly, smooth minimum-jerk segments between keyframes plus mocap-like
noise, with the gripper pointing straight down (R_R_G ~ diag(1, -1, -1), 180 deg from {R}).
"""

from __future__ import annotations

import numpy as np

from lfd.geometry import so3_exp
from lfd.types import PoseTrajectory

R_DOWN = np.diag([1.0, -1.0, -1.0])  # {G} z pointing down in a z-up {R}

# keyframes (phase in [0, 1], p m, yaw rad, finger distance m): approach, grasp, lift, carry, insert, release
_KEYS = np.array(
    [
        # s      x      y      z     yaw   d
        [0.00, -0.25, 0.10, 0.15, 0.00, 0.070],
        [0.15, -0.25, 0.10, 0.15, 0.00, 0.070],
        [0.25, -0.25, 0.10, 0.025, 0.30, 0.070],
        [0.32, -0.25, 0.10, 0.025, 0.30, 0.050],
        [0.42, -0.25, 0.10, 0.15, 0.30, 0.050],
        [0.62, 0.00, 0.00, 0.12, 0.00, 0.050],
        [0.80, 0.00, 0.00, 0.025, 0.00, 0.050],
        [0.86, 0.00, 0.00, 0.025, 0.00, 0.070],
        [1.00, 0.00, 0.00, 0.15, 0.00, 0.070],
    ]
)


def _min_jerk(s: np.ndarray, keys: np.ndarray) -> np.ndarray:
    """Piecewise minimum-jerk interpolation of keys[:, 1:] at phases s (vectorised)."""
    s = np.clip(s, 0.0, 1.0)
    k = np.clip(np.searchsorted(keys[:, 0], s, side="right") - 1, 0, len(keys) - 2)
    s0, s1 = keys[k, 0], keys[k + 1, 0]
    u = np.clip((s - s0) / (s1 - s0), 0.0, 1.0)[:, None]
    b = 10 * u**3 - 15 * u**4 + 6 * u**5
    return keys[k, 1:] * (1 - b) + keys[k + 1, 1:] * b


def synthetic_trajectories(
    n_trials: int = 4,
    n_samples: int = 2500,
    duration: float = 25.0,
    rng: np.random.Generator | int = 0,
    *,
    pos_noise: float = 2e-4,
    rot_noise: float = np.deg2rad(0.2),
    trial_offset: float = 2e-3,
    pace_jitter: float = 0.0,
    constant_finger: float | None = None,
    yaw_amplitude: float = 1.0,
    wrench: bool = True,
    invalid_gap: bool = False,
) -> list[PoseTrajectory]:
    """``n_trials`` noisy trials of the same motion; ``pace_jitter`` > 0 gives trials different paces.

    ``constant_finger`` fixes d_G (e.g. 0.05) exactly; ``invalid_gap`` marks 40 samples invalid
    (filled with garbage) in the middle of trial 0; ``yaw_amplitude`` scales the yaw keyframes.
    """
    rng = np.random.default_rng(rng)
    keys = _KEYS.copy()
    keys[:, 4] *= yaw_amplitude
    out = []
    for i in range(n_trials):
        dur = duration * (1.0 + pace_jitter * rng.uniform(-1, 1))
        t = np.linspace(0.0, dur, n_samples)
        # a smooth, monotone per-trial time warp (different pace in the middle of the task)
        s_lin = t / dur
        s = s_lin + pace_jitter * 0.5 * np.sin(np.pi * s_lin) * rng.uniform(-1, 1)
        k = keys.copy()
        k[1:-1, 1:4] += trial_offset * rng.standard_normal((len(k) - 2, 3))
        v = _min_jerk(s, k)
        p = v[:, :3] + pos_noise * rng.standard_normal((n_samples, 3))
        yaw = v[:, 3]
        tilt = 0.02 * rng.standard_normal(2)  # a small, constant per-trial tilt (rad)
        w = np.zeros((n_samples, 3))
        w[:, 2] = yaw
        w[:, :2] = tilt
        R = R_DOWN @ so3_exp(w + rot_noise * rng.standard_normal((n_samples, 3)))
        d = (
            v[:, 4] + 1e-4 * rng.standard_normal(n_samples)
            if constant_finger is None
            else np.full(n_samples, constant_finger)
        )
        valid = np.ones(n_samples, bool)
        if invalid_gap and i == 0:
            g = slice(n_samples // 2, n_samples // 2 + 40)
            valid[g] = False
            p[g] = 10.0  # garbage that must be excluded
            R[g] = np.eye(3)
            d[g] = 1.0
        wt = wr = None
        if wrench:
            wt = np.linspace(0.0, dur, 2 * n_samples)  # F/T at twice the mocap rate
            sw = np.interp(wt, t, s)
            push = np.exp(-0.5 * ((sw - 0.80) / 0.02) ** 2)  # insertion: pushing down on {R}
            wr = np.zeros((len(wt), 6))
            wr[:, 2] = -5.0 * push * (1 + 0.1 * rng.standard_normal())
            wr[:, 0] = 0.8 * push * rng.standard_normal()
            wr[:, 4] = 0.05 * push * rng.standard_normal()
            wr += 0.02 * rng.standard_normal(wr.shape)
        out.append(
            PoseTrajectory(
                trial=f"trial{i:02d}",
                t=t,
                p_R_G=p,
                R_R_G=R,
                d_G=d,
                n_markers=np.full(n_samples, 4),
                residual_rms=np.full(n_samples, 2e-4),
                filled=np.zeros(n_samples, bool),
                valid=valid,
                T_W_R=np.eye(4),
                wrench_t=wt,
                wrench=wr,
            )
        )
    return out
