"""The haptic signatures claimed for the replay, each as a defined per-trial statistic with a
bootstrap 95% CI (``lfd.analysis.bootstrap``). Wrench on {R}, in {R} (N, N*m); windows from the
task's phases on the reference clock (``lfd.analysis.phases``).

* ``tau_z``: does a seated part twist {R} harder? Per trial, in the demonstrations' twist window (a
  task without a twist: the same moments, from the settle to the end of the opening):
  the mean |M_z| (``twist_mean_abs_Mz``) and the peak |M_z| (``twist_peak_abs_Mz``); and without the
  twist: the peak |M_z| over the whole trial (``trial_peak_abs_Mz``, the whole-trial claim) and
  over the trial outside the twist window (``outside_twist_peak_abs_Mz``). Each: the mean of
  seated and of not-seated trials, their difference (seated - not) and the AUC of seated vs not,
  all with CIs.
* ``landing``: the most negative F_z from the start of the insertion to the end of its settle
  (``landing_min_Fz``, pressing down on {R} is negative), the mean of failures and successes, and
  the share of failures at or below -10 N; at that sample, does the moment tell the side of the
  held part's offset? A part pressing down with F_z < 0 at (x, y) in {R} makes M_x = y F_z and
  M_y = -x F_z, so sign(M_x) = -sign(y) and sign(M_y) = sign(x): ``mx_gives_side_y`` and
  ``my_gives_side_x`` are the share of trials in contact (F_z below -``CONTACT_N``) where the sign
  agrees, with the held part's y (x) in {R} at that sample (``landing_held_x_mm``, ``_y_mm``).
"""

from __future__ import annotations

import numpy as np

from lfd.analysis.bootstrap import bootstrap_auc, bootstrap_ci, bootstrap_diff_ci
from lfd.analysis.phases import span, window_mask

CONTACT_N = 2.0  # |F_z| above this at the landing sample: the held part presses on {R}
JAM_N = 10.0  # the claimed landing signature of a failure: F_z at or below -10 N


def _masked(x: np.ndarray, m: np.ndarray, fn) -> np.ndarray:
    """fn over the samples of each trial's row where m holds; NaN where m selects nothing."""
    if not m.any():
        return np.full(len(x), np.nan)
    return fn(x[:, m], axis=1)


def group_statistic(values, success, seed: int = 0) -> dict:
    """A per-trial statistic split by outcome: means of seated and of not-seated trials, their
    difference (seated - not), the AUC of seated vs not, each with a bootstrap 95% CI."""
    v = np.asarray(values, float)
    s = np.asarray(success, bool)
    return {
        "seated": bootstrap_ci(v[s], seed=seed),
        "not_seated": bootstrap_ci(v[~s], seed=seed),
        "difference": bootstrap_diff_ci(v[s], v[~s], seed=seed),
        "auc_seated": bootstrap_auc(v, s, seed=seed),
    }


def twist_window(phases) -> tuple[float, float] | None:
    """The twist phase, or for a task without a twist the same moments (settle to the end of opening:
    the part seated in the hand), so the statistic is defined with and without the twist."""
    return span(phases, "twist") or span(phases, "settle", "open")


def signature_columns(t, W, box_pose, phases) -> dict[str, np.ndarray | None]:
    """The per-trial values every statistic here is made of (N,) each; None where a window is missing."""
    t = np.asarray(t, float)
    W = np.asarray(W, float)
    Mz = np.abs(W[..., 5])
    tw = twist_window(phases)
    m = window_mask(t, tw)
    cols: dict[str, np.ndarray | None] = {
        "twist_mean_abs_Mz": _masked(Mz, m, np.nanmean) if tw else None,
        "twist_peak_abs_Mz": _masked(Mz, m, np.nanmax) if tw else None,
        "trial_peak_abs_Mz": np.nanmax(Mz, axis=1),
        "outside_twist_peak_abs_Mz": _masked(Mz, ~m, np.nanmax),
    }
    lw = span(phases, "insert", "settle" if phases and "settle" in phases else "insert")
    lm = window_mask(t, lw)
    for k in ("landing_Fz", "landing_Mx", "landing_My", "landing_held_x_mm", "landing_held_y_mm"):
        cols[k] = None
    if lm.any():
        idx = np.flatnonzero(lm)
        Fz = W[:, idx, 2]
        k = idx[np.argmin(np.where(np.isfinite(Fz), Fz, np.inf), axis=1)]  # each trial's landing sample
        rows = np.arange(len(W))
        bp = np.asarray(box_pose, float)
        cols.update(
            landing_Fz=W[rows, k, 2],
            landing_Mx=W[rows, k, 3],
            landing_My=W[rows, k, 4],
            landing_held_x_mm=bp[rows, k, 0] * 1e3,
            landing_held_y_mm=bp[rows, k, 1] * 1e3,
        )
    return cols


def tau_z_statistics(cols: dict, success, twist_window=None) -> dict:
    """The tau_z statistics (see the module doc), each split by outcome."""
    out = {"twist_window_s": list(twist_window) if twist_window else None, "unit": "N m"}
    for k in ("twist_mean_abs_Mz", "twist_peak_abs_Mz", "trial_peak_abs_Mz", "outside_twist_peak_abs_Mz"):
        v = cols.get(k)
        out[k] = None if v is None else group_statistic(v, success)
    if cols.get("twist_mean_abs_Mz") is None:
        out["note"] = "no twist or seated-hold phases in the demonstrations: only the whole-trial statistics"
    return out


def _sign_agreement(moment, offset, sign: float, contact) -> dict:
    ok = contact & np.isfinite(moment) & np.isfinite(offset) & (np.abs(offset) > 0)
    agree = (np.sign(moment[ok]) == sign * np.sign(offset[ok])).astype(float)
    return bootstrap_ci(agree)


def landing_statistics(cols: dict, success, landing_window=None) -> dict | None:
    """The landing signature (see the module doc); None without an insertion window."""
    if cols.get("landing_Fz") is None:
        return None
    s = np.asarray(success, bool)
    fz = np.asarray(cols["landing_Fz"], float)
    mx, my = np.asarray(cols["landing_Mx"], float), np.asarray(cols["landing_My"], float)
    bx, by = np.asarray(cols["landing_held_x_mm"], float), np.asarray(cols["landing_held_y_mm"], float)
    contact = fz < -CONTACT_N
    jam = (fz[~s] <= -JAM_N).astype(float)
    return {
        "window_s": list(landing_window) if landing_window else None,
        "unit": "N (F_z), N m (M_x, M_y)",
        "landing_min_Fz": group_statistic(fz, s),
        "failures_at_or_below_-10N": bootstrap_ci(jam),
        "mx_gives_side_y": {
            "all": _sign_agreement(mx, by, -1.0, contact),
            "failures": _sign_agreement(mx, by, -1.0, contact & ~s),
        },
        "my_gives_side_x": {
            "all": _sign_agreement(my, bx, 1.0, contact),
            "failures": _sign_agreement(my, bx, 1.0, contact & ~s),
        },
    }


def demo_signatures(t, W_mean, phases) -> dict | None:
    """The demonstration mean's own values of the same statistics (one number each)."""
    if W_mean is None or not phases:
        return None
    t = np.asarray(t, float)
    W = np.asarray(W_mean, float)[None]
    out = {}
    tw = twist_window(phases)
    if tw is not None:
        m = window_mask(t, tw)
        out["twist_mean_abs_Mz"] = float(np.nanmean(np.abs(W[0, m, 5])))
        out["twist_peak_abs_Mz"] = float(np.nanmax(np.abs(W[0, m, 5])))
    lw = span(phases, "insert", "settle" if "settle" in phases else "insert")
    if lw is not None:
        m = window_mask(t, lw)
        out["landing_min_Fz"] = float(np.nanmin(W[0, m, 2]))
    out["trial_peak_abs_Mz"] = float(np.nanmax(np.abs(W[0, :, 5])))
    return out
