"""Demonstration against replay wrench, phase by phase: on the common clock and after DTW.

The replay follows the reference's clock, but it lags, and a trial that jams on the rim reaches a
phase later than the demonstrations did; a point-by-point RMSE then mixes timing with force. Two
comparisons, both windowed by the task's phases (``lfd.analysis.phases``):

* ``clock``: the replay's wrench on the reference clock as it is;
* ``dtw``: each replay's wrench warped onto the demonstration mean by dynamic time warping on the
  standardised six axes (``lfd.stats.align.dtw_time_map``, a Sakoe-Chiba band), so each phase
  compares the parts of the signals that correspond.

Per phase: the RMSE of each axis over the phase window, mean over the trials, for each comparison.
"""

from __future__ import annotations

import numpy as np

from lfd.analysis.haptics import resample
from lfd.stats.align import dtw_time_map

AXES6 = ("Fx", "Fy", "Fz", "Mx", "My", "Mz")
BAND = 0.1  # fraction of the trial a DTW match may move: a few seconds, not a reordering of phases


def dtw_onto(
    t_ref: np.ndarray, W_ref: np.ndarray, t: np.ndarray, W: np.ndarray, band: float = BAND, max_points: int = 300
) -> np.ndarray:
    """W (T, 6) sampled at t, warped onto the clock t_ref of W_ref (T_ref, 6): (T_ref, 6)."""
    ok = np.all(np.isfinite(W_ref), axis=1)
    t_ref, W_ref = np.asarray(t_ref, float)[ok], np.asarray(W_ref, float)[ok]
    W = np.asarray(W, float)
    sd = np.maximum(np.nanstd(np.concatenate([W_ref, W]), axis=0), 1e-9)
    mu = np.nanmean(W_ref, axis=0)
    t_on_ref = dtw_time_map(np.asarray(t, float), (W - mu) / sd, t_ref, (W_ref - mu) / sd, max_points, band)
    # several replay samples on one reference time: average them; then sample at the reference times
    u, inv = np.unique(t_on_ref, return_inverse=True)
    Wu = np.stack([np.bincount(inv, weights=W[:, j]) / np.bincount(inv) for j in range(W.shape[1])], 1)
    out = np.full((len(ok), W.shape[1]), np.nan)
    out[ok] = np.stack([np.interp(t_ref, u, Wu[:, j]) for j in range(W.shape[1])], 1)
    return out


def windowed_rmse(t: np.ndarray, W: np.ndarray, W_ref: np.ndarray, phases: dict) -> dict:
    """{phase: {axis: RMSE mean over trials}} of W (N, T, 6) against W_ref (T, 6), both on t."""
    out = {}
    for name, (a, b) in phases.items():
        m = (t >= a) & (t <= b)
        if not m.any():
            continue
        d = W[:, m] - W_ref[None, m]
        with np.errstate(invalid="ignore"):
            r = np.sqrt(np.nanmean(d**2, axis=1))  # (N, 6)
        out[name] = {ax: float(np.nanmean(r[:, i])) for i, ax in enumerate(AXES6)}
    return out


def phase_aligned_comparison(t_demo, W_demo, t_rep, W_rep, phases: dict | None, dtw: bool = True) -> dict | None:
    """``{"clock": {phase: {axis: rmse}}, "dtw": {...} | None, "phases": {phase: [t0, t1]}}``, or
    None without phase windows or a demonstration wrench."""
    if not phases or W_demo is None:
        return None
    t_demo = np.asarray(t_demo, float)
    W_demo = np.asarray(W_demo, float)
    W_rep = np.asarray(W_rep, float)
    on_clock = resample(np.asarray(t_rep, float), W_rep, t_demo)
    out = {
        "phases": {k: [float(a), float(b)] for k, (a, b) in phases.items()},
        "clock": windowed_rmse(t_demo, on_clock, W_demo, phases),
        "dtw": None,
        "dtw_band": BAND,
    }
    if dtw:
        warped = np.stack([dtw_onto(t_demo, W_demo, t_rep, w) for w in W_rep])
        out["dtw"] = windowed_rmse(t_demo, warped, W_demo, phases)
    return out
