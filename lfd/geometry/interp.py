"""Interpolating sampled rotation / pose time series (piecewise geodesic), batched over queries."""

from __future__ import annotations

import numpy as np

from lfd.geometry.se3 import se3_interp
from lfd.geometry.so3 import _f64, slerp_so3


def _bracket(t_query, t):
    t = _f64(t)
    tq = _f64(t_query)
    if t.ndim != 1 or t.size < 1:
        raise ValueError("interp: sample times must be a non-empty 1-D array")
    if t.size > 1 and np.any(np.diff(t) <= 0):
        raise ValueError("interp: sample times must be strictly increasing")
    if t.size == 1:
        z = np.zeros(tq.shape, dtype=int)
        return z, z, np.zeros(tq.shape)
    i = np.clip(np.searchsorted(t, tq, side="right") - 1, 0, t.size - 2)
    s = np.clip((tq - t[i]) / (t[i + 1] - t[i]), 0.0, 1.0)  # clamp outside [t0, tN]
    return i, i + 1, s


def interp_so3(t_query, t, R) -> np.ndarray:
    """Rotations R (N, 3, 3) sampled at t (N,) -> (Q, 3, 3) at t_query (Q,) by slerp; held outside."""
    R = _f64(R)
    i, j, s = _bracket(t_query, t)
    return slerp_so3(R[i], R[j], s)


def interp_se3(t_query, t, T, interp: str = "decoupled") -> np.ndarray:
    """Poses T (N, 4, 4) sampled at t (N,) -> (Q, 4, 4) at t_query; ``interp`` as in ``se3_interp``."""
    T = _f64(T)
    i, j, s = _bracket(t_query, t)
    return se3_interp(T[i], T[j], s, interp=interp)
