"""Time alignment of trials recorded at different paces.

* ``none``  — the paper's default: time-indexed (metronome-paced), each trial's time from its start.
* ``phase`` — linear phase normalisation: each trial stretched to the mean duration.
* ``dtw``   — dynamic time warping of each trial onto a reference trial (the one of median
  duration) on standardised [p, r, d]; the warp is monotone and maps the trial's clock onto the
  reference clock, so wrench samples can be carried along with the same map.

All functions return, per trial, a monotone map as sample times on the new clock.
"""

from __future__ import annotations

import numpy as np

ALIGNMENTS = ("none", "phase", "dtw")


def dtw_path(a: np.ndarray, b: np.ndarray, band: float | None = None) -> np.ndarray:
    """Optimal DTW path between sequences a (n, F) and b (m, F) (sum of Euclidean distances), by
    dtaidistance's C implementation (the same paths as this module's former NumPy dynamic program,
    10x faster: BENCHMARKS.md, ``dtw``).

    ``band`` limits |i - j| <= band * (max(n, m) - 1) (Sakoe-Chiba, as a fraction of the length;
    dtaidistance widens it by |n - m| for sequences of unequal length). Returns the path as (L, 2)
    index pairs from (0, 0) to (n-1, m-1).
    """
    from dtaidistance import dtw, dtw_ndim

    a = np.ascontiguousarray(np.asarray(a, dtype=np.float64).reshape(len(a), -1))
    b = np.ascontiguousarray(np.asarray(b, dtype=np.float64).reshape(len(b), -1))
    window = None if band is None else int(np.floor(band * (max(len(a), len(b)) - 1))) + 1
    _, paths = dtw_ndim.warping_paths(a, b, window=window, inner_dist="euclidean", use_c=True)
    return np.array(dtw.best_path(paths), dtype=np.int64).reshape(-1, 2)


def dtw_time_map(
    t_a: np.ndarray, Y_a: np.ndarray, t_b: np.ndarray, Y_b: np.ndarray, max_points: int = 400, band: float | None = 0.25
) -> np.ndarray:
    """New times for trial a's samples on trial b's clock (monotone non-decreasing), via DTW.

    Both sequences are subsampled to the same number of points (at most ``max_points``), so the band is
    the same fraction of either; the matched pairs become a piecewise-linear monotone map interpolated
    at every sample of a.
    """
    k = min(max_points, len(t_a), len(t_b))
    ia = np.linspace(0, len(t_a) - 1, k).round().astype(int)  # distinct: each trial has >= k samples
    ib = np.linspace(0, len(t_b) - 1, k).round().astype(int)
    path = dtw_path(Y_a[ia], Y_b[ib], band)
    ta, tb = t_a[ia][path[:, 0]], t_b[ib][path[:, 1]]
    # several b per a: average them; then enforce a strictly usable monotone map
    ua, inv = np.unique(ta, return_inverse=True)
    tb_mean = np.bincount(inv, weights=tb) / np.bincount(inv)
    tb_mean = np.maximum.accumulate(tb_mean)
    return np.interp(t_a, ua, tb_mean)


def align_times(
    ts: list[np.ndarray], Ys: list[np.ndarray], method: str = "none", max_points: int = 400, band: float | None = 0.25
) -> list[np.ndarray]:
    """Per trial, its sample times on the common clock (each trial's t already starts at 0)."""
    if method not in ALIGNMENTS:
        raise ValueError(f"align={method!r}; expected one of {', '.join(ALIGNMENTS)}")
    if method == "none":
        return [np.asarray(t, dtype=np.float64) for t in ts]
    durations = np.array([t[-1] - t[0] for t in ts])
    if method == "phase":
        D = durations.mean()
        return [(t - t[0]) * (D / d) for t, d in zip(ts, durations)]
    # dtw on standardised features, onto the trial of median duration
    allY = np.concatenate(Ys)
    mu, sd = allY.mean(0), np.maximum(allY.std(0), 1e-9)
    ref = int(np.argsort(durations)[len(ts) // 2])
    Zref = (Ys[ref] - mu) / sd
    out = []
    for k, (t, Y) in enumerate(zip(ts, Ys)):
        if k == ref:
            out.append(np.asarray(t, dtype=np.float64))
        else:
            out.append(dtw_time_map(t, (Y - mu) / sd, ts[ref], Zref, max_points, band))
    return out
