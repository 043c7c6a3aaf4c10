"""What each summary.json figure of merit is called on a plot or in a table, and its unit.

The one place that turns a dotted summary key into words: ``replay.success_rate`` is "success
rate", ``regressor.rmse_vs_demos.pos_mm`` is "mean vs demos [mm]".  A key that is not listed keeps
its own name (a plugin's metric still gets a plot).
"""
from __future__ import annotations

# key: (label, unit, kind); kind "rate" is a proportion of trials (Wilson interval), else "value"
METRICS: dict[str, tuple[str, str, str]] = {
    "replay.success_rate": ("success rate", "", "rate"),
    "replay.ci95": ("success rate 95% CI (per job)", "", "value"),
    "replay.n_trials": ("replay trials", "", "value"),
    "replay.haptic_mismatch.torque_rmse_Nm.z": ("torque RMSE z vs demos", "N m", "value"),
    "replay.haptic_mismatch.force_rmse_N.z": ("force RMSE z vs demos", "N", "value"),
    "replay.haptic_mismatch.auc_peak_tau_z": ("AUC of peak |M_z| (success vs failure)", "", "value"),
    "analysis.outcomes.attribution.components.dx_mm.auc_abs.estimate": ("AUC of |dx| for failure", "", "value"),
    "analysis.outcomes.attribution.components.dy_mm.auc_abs.estimate": ("AUC of |dy| for failure", "", "value"),
    "analysis.outcomes.attribution.components.dyaw_deg.auc_abs.estimate": ("AUC of |dyaw| for failure", "", "value"),
    "analysis.outcomes.attribution.components.hand_y_mm.auc_abs.estimate": ("AUC of |in-hand y| for failure", "", "value"),
    "analysis.seating_bias.box_bias.x_mm.estimate": ("box bias of the reference at seating, x", "mm", "value"),
    "analysis.seating_bias.box_bias.y_mm.estimate": ("box bias of the reference at seating, y", "mm", "value"),
    "analysis.outcomes.tau_z.twist_mean_abs_Mz.auc_seated.estimate": ("AUC of twist-window mean |M_z| (seated)", "", "value"),
    "analysis.outcomes.landing.landing_min_Fz.not_seated.estimate": ("landing F_z of failures", "N", "value"),
    "replay.insertion.time_to_seat_s.estimate": ("time to seat after the release (seated trials)", "s", "value"),
    "replay.insertion.peak_force_N.estimate": ("peak contact force |F| at {R}", "N", "value"),
    "replay.insertion.wrench_rmse_dtw_force_N.estimate": ("force RMSE vs demos after DTW", "N", "value"),
    "replay.insertion.interventions.estimate": ("torque-filter interventions per trial", "", "value"),
    "placement.best_score": ("placement score", "", "value"),
    "placement.manipulability_mean": ("mean manipulability", "", "value"),
    "placement.tracking_err_mm_max": ("max tracking error", "mm", "value"),
    "regressor.rmse_vs_demos.pos_mm": ("mean vs demos", "mm", "value"),
    "regressor.n_components": ("components K", "", "value"),
    "filter.pos_err_mm_rms": ("filter position error RMS", "mm", "value"),
    "filter.rot_err_deg_rms": ("filter rotation error RMS", "deg", "value"),
    "calibration.dq_error_max_deg": ("max joint offset error", "deg", "value"),
    "calibration.base_error_mm": ("base error", "mm", "value"),
    "seconds": ("run time", "s", "value"),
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
    return key in METRICS and METRICS[key][2] == "rate"
