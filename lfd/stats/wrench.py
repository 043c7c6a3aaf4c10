"""Demonstration haptics: the wrench on {R} over time, mean and covariance across trials.

Each trial's wrench [Fx Fy Fz Mx My Mz] (N, N*m, on {R}, in {R}) is resampled onto the query times
on the common clock (the same time alignment as the poses): with ``window`` (the query spacing),
the mean of the F/T samples within +-window/2 of each query time (a box anti-aliasing filter: the
sensor runs at ~1 kHz, the reference at 100 Hz), else linear interpolation; the statistics are the
time-wise mean and the unbiased (ddof = 1) covariance over the trials that cover each time.
"""

from __future__ import annotations

import numpy as np

from lfd.world.ft_sensor import box_average


def box_resample(t: np.ndarray, y: np.ndarray, tq: np.ndarray, window: float | None) -> np.ndarray:
    """y (N, F) sampled at increasing t -> (T, F) at tq: the F/T processing both sides share
    (``lfd.world.ft_sensor.box_average``: box mean over +-window/2, else linear interpolation)."""
    return box_average(t, y, tq, window)


def resample_wrench(
    wrench_t: list[np.ndarray | None], wrench: list[np.ndarray | None], tq: np.ndarray, window: float | None = None
) -> np.ndarray:
    """(n_trials, T, 6), NaN where a trial has no wrench or tq is outside its wrench clock."""
    out = np.full((len(wrench), len(tq), 6), np.nan)
    for i, (t, w) in enumerate(zip(wrench_t, wrench)):
        if t is None or len(t) < 2:
            continue
        inside = (tq >= t[0]) & (tq <= t[-1])
        out[i, inside] = box_resample(t, w, tq[inside], window)
    return out


def timewise_stats(Y: np.ndarray, min_count: int = 1):
    """Mean (T, F) and covariance (T, F, F) over axis 0 of Y (n, T, F), ignoring NaN trials.

    Times covered by fewer than ``min_count`` trials are NaN; with one trial the covariance is 0.
    """
    ok = np.all(np.isfinite(Y), axis=2)  # (n, T)
    cnt = ok.sum(axis=0)  # (T,)
    Y0 = np.where(ok[..., None], Y, 0.0)
    with np.errstate(invalid="ignore", divide="ignore"):
        mean = Y0.sum(axis=0) / cnt[:, None]
        dev = np.where(ok[..., None], Y - mean[None], 0.0)
        cov = np.einsum("ntf,ntg->tfg", dev, dev) / np.maximum(cnt - 1, 1)[:, None, None]
    bad = cnt < max(min_count, 1)
    mean[bad] = np.nan
    cov[bad] = np.nan
    return mean, cov


def wrench_statistics(wrench_t, wrench, tq: np.ndarray, window: float | None = None):
    """(mean (T, 6), cov (T, 6, 6)) of the demonstrations' wrench at tq, or (None, None) if no
    trial has a wrench (of >= 2 finite samples: a trial whose samples were all dropped has none)."""
    if all(w is None or len(w) < 2 for w in wrench):
        return None, None
    return timewise_stats(resample_wrench(wrench_t, wrench, tq, window))
