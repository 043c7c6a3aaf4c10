"""How many demonstrations observed the gripper at each query time, and what the reference may use.

A trial contributes at time t only where the filter marked its pose valid (``PoseTrajectory.valid``)
and t lies inside its recording. Where fewer than ``min_trials_observed`` trials observe (capped at
the number of trials), the regression there rests on too few demonstrations to be their mean:

* a stretch at the end is excluded from the reference (it ends where enough trials last observe);
* a stretch at the start or inside, longer than ``max_unobserved_s``, is refused with one line
  (the robot cannot skip the middle of its path); shorter ones are bridged by the regression.

Runs where every trial is seen throughout give the same query times as before, bit for bit.
"""

from __future__ import annotations

import numpy as np

from lfd.errors import InputError


def observed_counts(demos, t: np.ndarray) -> np.ndarray:
    """(T,) int: trials whose pose is valid at each of the times ``t``."""
    return np.all(np.isfinite(demos.resample(t)), axis=2).sum(0)


def spans(t: np.ndarray, mask: np.ndarray) -> list[list[float]]:
    """[[start, end], ...] of the runs of True in ``mask`` (times of their first and last samples)."""
    edges = np.diff(np.concatenate([[0], mask.astype(int), [0]]))
    starts, ends = np.flatnonzero(edges == 1), np.flatnonzero(edges == -1) - 1
    return [[round(float(t[a]), 4), round(float(t[b]), 4)] for a, b in zip(starts, ends)]


def observed_times(demos, t: np.ndarray, min_trials: int, max_unobserved_s: float) -> tuple[np.ndarray, dict]:
    """The query times the reference keeps, and the coverage summary (counts compressed to spans)."""
    n = len(demos.t)
    need = min(int(min_trials), n)
    counts = observed_counts(demos, t)
    low = counts < need
    keep = len(t)
    if low.any():
        last_ok = np.flatnonzero(~low)
        keep = int(last_ok[-1]) + 1 if last_ok.size else 0
        for a, b in spans(t[:keep], low[:keep]) if keep else spans(t, low):
            if b - a > max_unobserved_s or keep == 0:
                unseen = [name for name, ok in zip(demos.trials, _observed_at(demos, 0.5 * (a + b))) if not ok]
                raise InputError(
                    f"regressor: from {a:.2f} s to {b:.2f} s only {int(counts[np.searchsorted(t, a)])} "
                    f"of {n} trials observe the gripper (unseen: {', '.join(unseen)}); expected at least "
                    f"regressor.min_trials_observed={need} (lower it, or leave those trials out)"
                )
    total = counts.size * n
    summary = {
        "min_trials_observed": need,
        "n_trials": n,
        "min_count": int(counts[:keep].min()) if keep else 0,
        "observed_fraction": round(float(counts.sum() / total), 4) if total else 0.0,
        "below": spans(t, low),
        "excluded_s": round(float(t[-1] - t[keep - 1]), 4) if 0 < keep < len(t) else 0.0,
        "spans_not_all_observed": spans(t, counts < n),
    }
    return t[:keep], summary


def _observed_at(demos, tq: float) -> np.ndarray:
    return np.all(np.isfinite(demos.resample(np.array([tq]))), axis=2)[:, 0]


def coverage_warnings(cov: dict) -> list[str]:
    if not cov["excluded_s"]:
        return []
    return [
        f"the last {cov['excluded_s']:.2f} s of the demonstrations are excluded from the reference: fewer than "
        f"regressor.min_trials_observed={cov['min_trials_observed']} trials observe the gripper there"
    ]
