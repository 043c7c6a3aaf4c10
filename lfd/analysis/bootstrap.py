"""Percentile bootstrap intervals for the replay's statistics (one sample, two groups, an AUC).

Every interval is drawn from a fixed-seed generator, so a run's summary is reproducible; the
resamples are vectorised (``n_boot`` x n indices at once). With fewer than two values (or an empty
group) the interval is NaN: one trial says nothing about the spread.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from lfd.analysis.haptics import auc

N_BOOT = 2000
LEVEL = 0.95


def _rng(seed) -> np.random.Generator:
    return seed if isinstance(seed, np.random.Generator) else np.random.default_rng(seed)


def _percentiles(boot: np.ndarray, level: float) -> tuple[float, float]:
    boot = boot[np.isfinite(boot)]
    if boot.size == 0:
        return float("nan"), float("nan")
    a = (1 - level) / 2
    lo, hi = np.quantile(boot, [a, 1 - a])
    return float(lo), float(hi)


def _vector_stat(stat: Callable) -> Callable:
    """``stat`` applied along the last axis (np.mean, np.median, ... accept ``axis``)."""

    def f(x):
        try:
            return stat(x, axis=-1)
        except TypeError:
            return np.apply_along_axis(stat, -1, x)

    return f


def bootstrap_ci(x, stat: Callable = np.mean, n_boot: int = N_BOOT, level: float = LEVEL, seed=0) -> dict:
    """``{"estimate", "ci95": [lo, hi], "n"}``: stat(x) and its percentile bootstrap interval (NaN-free x)."""
    x = np.asarray(x, float)
    x = x[np.isfinite(x)]
    n = len(x)
    if n == 0:
        return {"estimate": None, "ci95": [None, None], "n": 0}
    f = _vector_stat(stat)
    est = float(f(x[None])[0])
    if n < 2:
        return {"estimate": est, "ci95": [None, None], "n": n}
    idx = _rng(seed).integers(0, n, (n_boot, n))
    lo, hi = _percentiles(f(x[idx]), level)
    return {"estimate": est, "ci95": [lo, hi], "n": n}


def bootstrap_diff_ci(a, b, stat: Callable = np.mean, n_boot: int = N_BOOT, level: float = LEVEL, seed=0) -> dict:
    """stat(a) - stat(b) with each group resampled on its own: ``{"estimate", "ci95", "n": [na, nb]}``."""
    a = np.asarray(a, float)
    b = np.asarray(b, float)
    a, b = a[np.isfinite(a)], b[np.isfinite(b)]
    if len(a) == 0 or len(b) == 0:
        return {"estimate": None, "ci95": [None, None], "n": [len(a), len(b)]}
    f = _vector_stat(stat)
    est = float(f(a[None])[0] - f(b[None])[0])
    if len(a) < 2 or len(b) < 2:
        return {"estimate": est, "ci95": [None, None], "n": [len(a), len(b)]}
    rng = _rng(seed)
    boot = f(a[rng.integers(0, len(a), (n_boot, len(a)))]) - f(b[rng.integers(0, len(b), (n_boot, len(b)))])
    lo, hi = _percentiles(boot, level)
    return {"estimate": est, "ci95": [lo, hi], "n": [len(a), len(b)]}


def _rank_auc(P: np.ndarray, Q: np.ndarray) -> np.ndarray:
    """AUC of each row pair (B, n1) vs (B, n0) from mid-ranks (ties count one half), O(n log n) a row."""
    n1, n0 = P.shape[1], Q.shape[1]
    from scipy.stats import rankdata  # ~0.6 s to import: not on the path of a command that only composes

    r = rankdata(np.concatenate([P, Q], axis=1), axis=1)
    return (r[:, :n1].sum(1) - n1 * (n1 + 1) / 2) / (n1 * n0)


def bootstrap_auc(scores, positive, n_boot: int = N_BOOT, level: float = LEVEL, seed=0) -> dict:
    """AUC of ``scores`` for ``positive`` with a stratified bootstrap interval (each class resampled
    within itself, so every resample has both): ``{"estimate", "ci95", "n": [n_pos, n_neg]}``."""
    s = np.asarray(scores, float)
    pos = np.asarray(positive, bool)
    keep = np.isfinite(s)
    s, pos = s[keep], pos[keep]
    p, q = s[pos], s[~pos]
    n = [len(p), len(q)]
    if not p.size or not q.size:
        return {"estimate": None, "ci95": [None, None], "n": n}
    est = auc(s, pos)
    if len(p) < 2 and len(q) < 2:
        return {"estimate": est, "ci95": [None, None], "n": n}
    rng = _rng(seed)
    P = p[rng.integers(0, len(p), (n_boot, len(p)))]
    Q = q[rng.integers(0, len(q), (n_boot, len(q)))]
    boot = _rank_auc(P, Q)
    lo, hi = _percentiles(boot, level)
    return {"estimate": est, "ci95": [lo, hi], "n": n}
