"""The evaluation table from per-trial records: per row the success rate with its robot-clustered 95 %
interval and the lowest per-robot Wilson bound, the haptic mismatch and the peak force with clustered
intervals; per paired comparison the stratified sign-flip p-value, its Holm adjustment within the table
and the ratio of the two arms' DTW mismatches with a clustered interval (``lfd.analysis.clustered``).

A trial record is a flat dict (one line of trials.csv): ``row``, ``split``, ``demo_seed``, ``robot_seed``,
``trial``, ``success`` and the metrics named in ``METRICS``. The cluster is the robot; two rows are paired
on (demo_seed, robot_seed, trial): the same robot, demonstrations and displacement. The table's files:
``lfd.analysis.evaluation_files``.
"""

from __future__ import annotations

import numpy as np

from lfd.analysis import clustered as cl
from lfd.analysis.insertion import peak_force
from lfd.analysis.proportions import mcnemar_exact

# per-trial metrics: record key -> (label, unit)
METRICS = {
    "dtw_force_N": ("DTW force mismatch", "N"),
    "dtw_torque_Nm": ("DTW torque mismatch", "N m"),
    "peak_force_N": ("peak |F|", "N"),
}
TRIAL_FIELDS = [
    "row",
    "split",
    "demo_seed",
    "robot_seed",
    "displacement_seed",
    "trial",
    "dx_mm",
    "dy_mm",
    "dyaw_deg",
    "success",
    "dtw_force_N",
    "dtw_torque_Nm",
    "peak_force_N",
    "interventions",
    "penetration_mm",
    "grip_penetration_mm",
    "floor_force_N",
    "floor_torque_Nm",
]
# each DTW mismatch and the demonstrations' own (``lfd.studies.haptic_floor``: each demonstration against the
# mean of the others), the same for every trial of a demonstration set: the row's mismatch over the floor
FLOORS = {"dtw_force_N": "floor_force_N", "dtw_torque_Nm": "floor_torque_Nm"}
PAIR_KEY = ("demo_seed", "robot_seed", "trial")


def trial_records(rep, per_trial: list[dict]) -> list[dict]:
    """Per-trial outcomes of one replay: success, displacement, interventions, penetration and the peak |F|
    from the ``Replay`` artefact ``rep``; the DTW mismatch (norm over the axes of the per-axis RMSE after
    warping) and the pads' penetration from the replay summary's ``trials`` (``per_trial``)."""
    if len(per_trial) != len(rep.success):
        raise ValueError(f"the replay summary has {len(per_trial)} trials, its artefact {len(rep.success)}")
    peak = peak_force(rep.wrench)
    out = []
    for i, t in enumerate(per_trial):
        dtw = t.get("wrench_rmse_dtw") or {}
        out.append(
            {
                "trial": i,
                "dx_mm": float(rep.displacement[i, 0] * 1e3),
                "dy_mm": float(rep.displacement[i, 1] * 1e3),
                "dyaw_deg": float(np.rad2deg(rep.displacement[i, 2])),
                "success": bool(rep.success[i]),
                "dtw_force_N": float(np.linalg.norm(dtw["force_N"])) if "force_N" in dtw else None,
                "dtw_torque_Nm": float(np.linalg.norm(dtw["torque_Nm"])) if "torque_Nm" in dtw else None,
                "peak_force_N": float(peak[i]),
                "interventions": int(rep.interventions[i]),
                "penetration_mm": float(rep.penetration_mm[i]),
                "grip_penetration_mm": float(t.get("grip_penetration_mm", np.nan)),
            }
        )
    return out


def _col(trials: list[dict], key: str, dtype=float) -> np.ndarray:
    return np.array([np.nan if t.get(key) is None else t[key] for t in trials], dtype=dtype)


def row_statistics(trials: list[dict], seed: int = 0) -> dict:
    """One row's statistics from its trial records (robot = cluster)."""
    robots = _col(trials, "robot_seed", int)
    success = _col(trials, "success", bool)
    rate = cl.clustered_rate(success, robots, seed=seed)
    demos = _col(trials, "demo_seed", int)
    per_demo = {int(d): float(success[demos == d].mean()) for d in np.unique(demos)}
    out = {
        "n_trials": len(trials),
        "n_robots": len(np.unique(robots)),
        "n_demo_sets": len(per_demo),
        "successes": rate["successes"],
        "rate": rate["estimate"],
        "rate_ci95": rate["ci95"],
        "rate_wilson_pooled": rate["wilson_pooled"],
        "min_robot_wilson_lo": rate["min_cluster_wilson_lo"],
        "per_robot": rate["per_cluster"],
        "rate_per_demo_set": per_demo,
    }
    for key in METRICS:
        m = cl.clustered_mean(_col(trials, key), robots, seed=seed)
        out[key] = {"mean": m["estimate"], "ci95": m["ci95"], "n": m["n"]}
    for key, floor in FLOORS.items():  # over all trials, and over the seated ones (issue 27's target)
        a, b = _col(trials, key), _col(trials, floor)
        for suffix, m in (("", np.ones(len(a), bool)), ("_seated", success)):
            r = cl.paired_ratio_of_means(a[m], b[m], robots[m], seed=seed)
            out[f"{key}_over_floor{suffix}"] = {"estimate": r["estimate"], "ci95": r["ci95"], "n": r["n"]}
        out[floor] = float(np.nanmean(b)) if np.isfinite(b).any() else float("nan")
    out["peak_force_N_max"] = float(np.nanmax(_col(trials, "peak_force_N"))) if trials else float("nan")
    out["penetration_mm_max"] = float(np.nanmax(_col(trials, "penetration_mm"))) if trials else float("nan")
    out["interventions_mean"] = float(np.nanmean(_col(trials, "interventions"))) if trials else float("nan")
    return out


def paired(trials_a: list[dict], trials_b: list[dict]) -> tuple[list[dict], list[dict]]:
    """The trials both rows ran (same demonstrations, robot, displacement), in one order."""
    index_b = {tuple(t[k] for k in PAIR_KEY): t for t in trials_b}
    pa = [t for t in trials_a if tuple(t[k] for k in PAIR_KEY) in index_b]
    return pa, [index_b[tuple(t[k] for k in PAIR_KEY)] for t in pa]


def comparison_statistics(trials_a: list[dict], trials_b: list[dict], seed: int = 0) -> dict:
    """Row A against row B on their paired trials: rates, the stratified sign-flip test (primary), the
    pooled exact McNemar and Durkalski's clustered McNemar (references), the clustered rate difference
    and the ratio A / B of the mean DTW mismatches (all pairs; pairs seated in both)."""
    pa, pb = paired(trials_a, trials_b)
    robots = _col(pa, "robot_seed", int)
    sa, sb = _col(pa, "success", bool), _col(pb, "success", bool)
    flip = cl.cluster_sign_flip_test(sa, sb, robots, seed=seed)
    out = {
        "n_pairs": len(pa),
        "n_robots": len(np.unique(robots)),
        "rate_a": float(sa.mean()) if len(pa) else float("nan"),
        "rate_b": float(sb.mean()) if len(pa) else float("nan"),
        "a_only": flip["a_only"],
        "b_only": flip["b_only"],
        "p": flip["p"],
        "p_exact": flip["exact"],
        "d_per_robot": flip["d_per_cluster"],
        "p_mcnemar_pooled": mcnemar_exact(flip["a_only"], flip["b_only"]),
        "p_mcnemar_clustered": cl.clustered_mcnemar(sa, sb, robots)["p"],
    }
    diff = cl.paired_rate_difference(sa, sb, robots, seed=seed)
    out["rate_difference"] = {"estimate": diff["estimate"], "ci95": diff["ci95"]}
    both = sa & sb
    for key in ("dtw_force_N", "dtw_torque_Nm"):
        a, b = _col(pa, key), _col(pb, key)
        r_all = cl.paired_ratio_of_means(a, b, robots, seed=seed)
        r_seat = cl.paired_ratio_of_means(a[both], b[both], robots[both], seed=seed)
        out[f"ratio_{key}"] = {"estimate": r_all["estimate"], "ci95": r_all["ci95"], "n": r_all["n"]}
        out[f"ratio_{key}_seated"] = {"estimate": r_seat["estimate"], "ci95": r_seat["ci95"], "n": r_seat["n"]}
    return out


def table(trials: list[dict], rows: list[str], comparisons: list[tuple[str, str]], seed: int = 0) -> dict:
    """Every row's and comparison's statistics, with Holm's adjustment over the table's comparisons."""
    by_row = {r: [t for t in trials if t["row"] == r] for r in rows}
    out_rows = {r: row_statistics(by_row[r], seed) for r in rows}
    comps = [{"a": a, "b": b, **comparison_statistics(by_row[a], by_row[b], seed)} for a, b in comparisons]
    for c, p in zip(comps, cl.holm([c["p"] for c in comps])):
        c["p_holm"] = float(p)
    return {"rows": out_rows, "comparisons": comps}
