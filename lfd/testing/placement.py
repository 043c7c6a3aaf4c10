"""A synthetic Reference for tests and benchmarks (no upstream stages needed)."""

from __future__ import annotations

import numpy as np

from lfd.geometry.so3 import rot_z
from lfd.types import Reference


def synthetic_reference(
    duration: float = 25.0,
    rate: float = 100.0,
    radius: float = 0.12,
    z0: float = 0.10,
    z_amp: float = 0.08,
    yaw_amp: float = 0.6,
    offset=(0.0, 0.0, 0.0),
):
    """A smooth closed path above {R} (box-in-box-like: descend, move, rise) with the gripper
    pointing down, R = Rz(yaw(t)) diag(1, -1, -1). Speeds up to about 0.1 m/s."""
    t = np.arange(int(round(duration * rate)) + 1) / rate
    s = 0.5 - 0.5 * np.cos(2 * np.pi * t / duration)  # smooth 0 -> 1 -> 0
    ph = 2 * np.pi * t / duration
    p = np.stack([radius * np.sin(2 * ph), radius * (1 - np.cos(ph)) - radius * 0.5, z0 + z_amp * (1 - s)], 1)
    p = p + np.asarray(offset, float)
    yaw = yaw_amp * np.sin(ph)
    R = rot_z(yaw) @ np.diag([1.0, -1.0, -1.0])
    d = np.full_like(t, 0.05)
    cov = np.tile(np.eye(7) * 1e-6, (len(t), 1, 1))
    return Reference(t=t, p=p, R=R, d=d, cov=cov, regressor="synthetic")
