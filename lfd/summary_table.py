"""The compact table a run prints at its end (and the analysis stage keeps in its summary): one row
per stage that ran, its time and its figures of merit, read from ``summary.json``'s sections."""

from __future__ import annotations

from typing import Any

# The figures of merit each stage contributes to the final table: (label, key path, format).
HEADLINES: dict[str, list[tuple[str, str, str]]] = {
    "demos": [
        ("source", "name", "{}"),
        ("trials", "n_trials", "{}"),
        ("trials", "trials", "{}"),
        ("all inserted", "all_inserted", "{}"),
    ],
    "filter": [
        ("pose err", "pos_err_mm_rms", "{:.3f} mm"),
        ("rot err", "rot_err_deg_rms", "{:.3f} deg"),
        ("frames filled", "frames_filled", "{}"),
    ],
    "regressor": [
        ("method", "name", "{}"),
        ("K", "n_components", "{}"),
        ("mean vs demos", "rmse_vs_demos.pos_mm", "{:.2f} mm"),
    ],
    "placement": [
        ("base x", "best.x", "{:+.2f} m"),
        ("base y", "best.y", "{:+.2f} m"),
        ("score", "best_score", "{:.4f}"),
        ("track err", "tracking_err_mm_max", "{:.3f} mm"),
    ],
    "calibration": [
        ("method", "method", "{}"),
        ("dq err max", "dq_error_max_deg", "{:.3f} deg"),
        ("base err", "base_error_mm", "{:.2f} mm"),
    ],
    "replay": [
        ("success", "success_rate", "{:.0%}"),
        ("95% CI", "ci95", "[{0[0]:.2f}, {0[1]:.2f}]"),
        ("torque rmse z", "haptic_mismatch.torque_rmse_Nm.z", "{:.3f} N*m"),
        ("largest peak |F|", "insertion.peak_force_N_max", "{:.1f} N"),
    ],
    "analysis": [
        ("decisive", "outcomes.attribution.decisive", "{}"),
        ("held bias at seating y", "seating_bias.held_bias.y_mm.estimate", "{:+.2f} mm"),
    ],
}


def _get(d: Any, dotted: str) -> Any:
    for part in dotted.split("."):
        if not isinstance(d, dict) or part not in d:
            return None
        d = d[part]
    return d


def headline_rows(summary: dict) -> list[tuple[str, str, str]]:
    """(stage, seconds, "label value, ...") per stage that ran."""
    rows = []
    for stage, info in summary.get("stages", {}).items():
        parts = []
        for label, key, fmt in HEADLINES.get(stage, []):
            v = _get(summary.get(stage, {}), key)
            if v is not None:
                try:
                    parts.append(f"{label} {fmt.format(v)}")
                except (TypeError, ValueError, IndexError):
                    parts.append(f"{label} {v}")
        secs = info.get("seconds")
        t = "-" if secs is None else f"{secs:.2f} s" + (" (cached)" if info.get("cached") else "")
        rows.append((stage, t, ", ".join(parts)))
    return rows


def format_table(summary: dict, times: bool = True) -> str:
    """The table: a header, a rule, then ``stage  time  label value, ...`` per stage that ran
    (``times=False``: without the time column, which is the machine's, not the run's result)."""
    rows = [("stage", "time", "result")] + headline_rows(summary)
    if not times:
        rows = [(a, "", c) for a, _, c in rows]
    w0 = max(len(r[0]) for r in rows)
    w1 = max(len(r[1]) for r in rows)
    lines = [(f"{a:<{w0}}  {b:<{w1}}  {c}" if times else f"{a:<{w0}}  {c}") for a, b, c in rows]
    lines.insert(1, "-" * max(len(line) for line in lines))
    return "\n".join(lines)
