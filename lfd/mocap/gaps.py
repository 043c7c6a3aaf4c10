"""Gap filling: poses missing in some frames are interpolated on SE(3) across short gaps.

A gap is a run of frames without a pose. It is bounded by the last frame before and the first
frame after it; its length is the time between those two (for a gap at the start or end of the
trial: from the trial's first/last sample to the nearest pose). Gaps up to ``max_gap_s`` are
filled (``filled``); longer ones are still given finite values (interpolated or held, so arrays
stay finite) but flagged ``valid = False`` and excluded downstream. Vectorised, no loop over gaps.
"""

from __future__ import annotations

import numpy as np

from lfd.geometry import se3_interp


def _neighbours(have: np.ndarray):
    N = have.size
    idx = np.arange(N)
    prev = np.maximum.accumulate(np.where(have, idx, -1))
    nxt = np.minimum.accumulate(np.where(have, idx, N)[::-1])[::-1]
    return prev, nxt


def gap_lengths(t: np.ndarray, have: np.ndarray) -> np.ndarray:
    """(N,) duration (s) of the gap each frame sits in (0 where ``have``; inf if no pose at all)."""
    N = have.size
    if not have.any():
        return np.full(N, np.inf)
    prev, nxt = _neighbours(have)
    t0 = np.where(prev >= 0, t[np.clip(prev, 0, N - 1)], t[0])
    t1 = np.where(nxt < N, t[np.clip(nxt, 0, N - 1)], t[-1])
    return np.where(have, 0.0, t1 - t0)


def fill_poses(t: np.ndarray, T: np.ndarray, have: np.ndarray, max_gap_s: float, interp: str = "decoupled"):
    """Return (T_filled, filled, valid). ``T`` (N, 4, 4) may hold anything where ``have`` is False."""
    N = have.size
    T = np.array(T, float, copy=True)
    if not have.any():
        return np.broadcast_to(np.eye(4), (N, 4, 4)).copy(), np.zeros(N, bool), np.zeros(N, bool)
    prev, nxt = _neighbours(have)
    miss = ~have
    i0 = np.where(prev >= 0, prev, nxt)  # edge gaps: hold the nearest pose
    i1 = np.where(nxt < N, nxt, prev)
    den = t[i1] - t[i0]
    s = np.where(den > 0, (t - t[i0]) / np.where(den > 0, den, 1.0), 0.0)
    m = np.flatnonzero(miss)
    if m.size:
        T[m] = se3_interp(T[i0[m]], T[i1[m]], np.clip(s[m], 0, 1), interp=interp)
    length = gap_lengths(t, have)
    short = miss & (length <= max_gap_s + 1e-9)
    return T, short, have | short


def fill_scalar(t: np.ndarray, x: np.ndarray, max_gap_s: float):
    """Linear interpolation of a scalar series over NaNs; returns (x_filled, filled, valid)."""
    have = np.isfinite(x)
    if not have.any():
        return np.zeros_like(x), np.zeros(x.size, bool), np.zeros(x.size, bool)
    xf = np.interp(t, t[have], x[have])
    length = gap_lengths(t, have)
    short = ~have & (length <= max_gap_s + 1e-9)
    return xf, short, have | short


def runs(mask: np.ndarray) -> list[tuple[int, int]]:
    """Half-open [start, stop) index runs where ``mask`` is True."""
    m = np.concatenate([[False], np.asarray(mask, bool), [False]])
    d = np.diff(m.astype(int))
    return list(zip(np.flatnonzero(d == 1).tolist(), np.flatnonzero(d == -1).tolist()))
