"""What each summary.json figure of merit is called on a plot or in a table, its unit and the values
it can take.

The one place that turns a dotted summary key into words: ``replay.success_rate`` is "success
rate", ``regressor.rmse_vs_demos.pos_mm`` is "mean vs demos [mm]".  A key that is not listed keeps
its own name (a plugin's metric still gets a plot) and is taken to be any real number.  Each
quantity has one definition: the mean of the trials' peak contact forces and the largest of them
are two keys with two names.
"""

from __future__ import annotations

import math
from typing import NamedTuple

# where a quantity's values lie: a pooled interval is cut to it (the mean lies there too)
REAL = (-math.inf, math.inf)
NONNEG = (0.0, math.inf)
UNIT = (0.0, 1.0)


class Metric(NamedTuple):
    label: str
    unit: str
    kind: str  # "rate": a proportion of trials (Wilson interval, shown in %); "fraction": in [0, 1], shown in %;
    #            "value": anything else (Student-t interval)
    support: tuple[float, float] = NONNEG


_M = Metric
METRICS: dict[str, Metric] = {
    "replay.success_rate": _M("success rate", "", "rate", UNIT),
    "replay.ci95": _M("success rate 95% CI (per job)", "", "fraction", UNIT),
    "replay.n_trials": _M("replay trials", "", "value"),
    "replay.haptic_mismatch.torque_rmse_Nm.z": _M("torque RMSE z vs demos", "N m", "value"),
    "replay.haptic_mismatch.force_rmse_N.z": _M("force RMSE z vs demos", "N", "value"),
    "replay.haptic_mismatch.auc_peak_tau_z": _M("AUC of peak |M_z| (success vs failure)", "", "value", UNIT),
    "analysis.outcomes.attribution.components.dx_mm.auc_abs.estimate": _M("AUC of |dx| for failure", "", "value", UNIT),
    "analysis.outcomes.attribution.components.dy_mm.auc_abs.estimate": _M("AUC of |dy| for failure", "", "value", UNIT),
    "analysis.outcomes.attribution.components.dyaw_deg.auc_abs.estimate": _M(
        "AUC of |dyaw| for failure", "", "value", UNIT
    ),
    "analysis.outcomes.attribution.components.hand_y_mm.auc_abs.estimate": _M(
        "AUC of |in-hand y| for failure", "", "value", UNIT
    ),
    "analysis.seating_bias.held_bias.x_mm.estimate": _M(
        "held part's bias of the reference at seating, x", "mm", "value", REAL
    ),
    "analysis.seating_bias.held_bias.y_mm.estimate": _M(
        "held part's bias of the reference at seating, y", "mm", "value", REAL
    ),
    "analysis.outcomes.tau_z.twist_mean_abs_Mz.auc_seated.estimate": _M(
        "AUC of twist-window mean |M_z| (seated)", "", "value", UNIT
    ),
    "analysis.outcomes.landing.landing_min_Fz.not_seated.estimate": _M("landing F_z of failures", "N", "value", REAL),
    "replay.insertion.time_to_seat_s.estimate": _M("time to seat after the release (seated trials)", "s", "value"),
    "replay.insertion.peak_force_N.estimate": _M("peak contact force |F| at {R}, mean over trials", "N", "value"),
    "replay.insertion.peak_force_N_max": _M("peak contact force |F| at {R}, largest over trials", "N", "value"),
    "replay.insertion.wrench_rmse_dtw_force_N.estimate": _M("force RMSE vs demos after DTW", "N", "value"),
    "replay.insertion.interventions.estimate": _M("torque-filter interventions per trial", "", "value"),
    "placement.best_score": _M("placement score", "", "value"),
    "placement.manipulability_mean": _M("mean manipulability", "", "value"),
    "placement.tracking_err_mm_max": _M("max tracking error", "mm", "value"),
    "regressor.rmse_vs_demos.pos_mm": _M("mean vs demos", "mm", "value"),
    "regressor.n_components": _M("components K", "", "value"),
    "filter.pos_err_mm_rms": _M("filter position error RMS", "mm", "value"),
    "filter.rot_err_deg_rms": _M("filter rotation error RMS", "deg", "value"),
    "calibration.dq_error_max_deg": _M("max joint offset error", "deg", "value"),
    "calibration.base_error_mm": _M("base error", "mm", "value"),
    "seconds": _M("run time", "s", "value"),
}

# the number of trials behind each rate: pooled rates weigh every job by its trials
RATE_TRIALS: dict[str, str] = {"replay.success_rate": "replay.n_trials"}


def label(key: str) -> str:
    """The metric's words, without the unit ("mean vs demos")."""
    return METRICS[key][0] if key in METRICS else key


def unit(key: str) -> str:
    return METRICS[key][1] if key in METRICS else ""


def axis_label(key: str) -> str:
    """The metric's words with its unit in brackets ("mean vs demos [mm]")."""
    u = unit(key)
    return f"{label(key)} [{u}]" if u else label(key)


def is_rate(key: str) -> bool:
    return key in METRICS and METRICS[key].kind == "rate"


def in_percent(key: str) -> bool:
    """A rate or another fraction in [0, 1]: shown as a percentage."""
    return key in METRICS and METRICS[key].kind in ("rate", "fraction")


def support(key: str) -> tuple[float, float]:
    """(lowest, highest) value the quantity can take (any real for a key not listed)."""
    return METRICS[key].support if key in METRICS else REAL


def percent(x: float) -> str:
    """A fraction as a percentage with 3 significant digits: 0.8 -> '80%', 0.6273 -> '62.7%'."""
    return f"{100 * x:.3g}%"
