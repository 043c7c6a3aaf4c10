"""Paired and unpaired statistics of success rates: Wilson intervals and the exact McNemar test.

Two arms (say ``calibration=joint_offsets`` and ``calibration=none``) run the same trials (same
robot, same box displacement, same noise draws): a trial is a pair of outcomes. Only the
discordant pairs tell the arms apart: ``b`` trials where only arm A succeeded, ``c`` where only B
did. Under "no difference" each discordant pair is a fair coin, so the exact McNemar test is the
two-sided binomial test of b against Binomial(b + c, 1/2).
"""

from __future__ import annotations

import numpy as np
from scipy import stats

from lfd.analysis.haptics import wilson_interval

__all__ = ["wilson_interval", "mcnemar_exact", "paired_outcomes"]


def mcnemar_exact(b: int, c: int) -> float:
    """Two-sided exact McNemar p-value from the discordant counts b (A only) and c (B only): the binomial
    test of b against Binomial(b + c, 1/2) (``scipy.stats.binomtest``, = min(1, 2 P[X <= min(b, c)]));
    1.0 without discordant pairs."""
    if b < 0 or c < 0 or int(b) != b or int(c) != c:
        raise ValueError(f"mcnemar_exact: b={b}, c={c}; expected counts >= 0")
    n = int(b + c)
    if n == 0:
        return 1.0
    return float(stats.binomtest(int(b), n, 0.5).pvalue)


def paired_outcomes(a, b) -> dict:
    """The paired comparison of two arms' per-trial successes (same trials, same order).

    Returns both rates with Wilson 95% intervals, the 2x2 table (both, a_only, b_only, neither),
    the exact McNemar p-value and the difference of rates."""
    a, b = np.asarray(a, bool), np.asarray(b, bool)
    if a.shape != b.shape or a.ndim != 1:
        raise ValueError(f"paired_outcomes: expected two equal 1-d arrays of outcomes, got {a.shape} and {b.shape}")
    n = len(a)
    ka, kb = int(a.sum()), int(b.sum())
    a_only, b_only = int((a & ~b).sum()), int((~a & b).sum())
    return {
        "n": n,
        "a": {"successes": ka, "rate": ka / n if n else float("nan"), "ci95": list(wilson_interval(ka, n))},
        "b": {"successes": kb, "rate": kb / n if n else float("nan"), "ci95": list(wilson_interval(kb, n))},
        "both": int((a & b).sum()),
        "a_only": a_only,
        "b_only": b_only,
        "neither": int((~a & ~b).sum()),
        "rate_difference": (ka - kb) / n if n else float("nan"),
        "mcnemar_p": mcnemar_exact(a_only, b_only),
    }
