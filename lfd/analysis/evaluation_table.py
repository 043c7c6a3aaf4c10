"""The evaluation table from per-trial records: per row the success rate with its robot-clustered 95 %
interval and the lowest per-robot Wilson bound, the haptic mismatch and the peak force with clustered
intervals; per paired comparison the stratified sign-flip p-value, its Holm adjustment within the table
and the ratio of the two arms' DTW mismatches with a clustered interval (``lfd.analysis.clustered``).

A trial record is a flat dict (one line of trials.csv): ``row``, ``split``, ``demo_seed``, ``robot_seed``,
``trial``, ``success`` and the metrics named in ``METRICS``. The cluster is the robot; two rows are paired
on (demo_seed, robot_seed, trial): the same robot, demonstrations and displacement.
"""

from __future__ import annotations

import csv
import io
import json
from pathlib import Path

import numpy as np

from lfd.analysis import clustered as cl
from lfd.analysis.insertion import peak_force
from lfd.analysis.proportions import mcnemar_exact
from lfd.safe_io import atomic_write as _atomic_write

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


# -- writing -----------------------------------------------------------------------------------------


def _f(x, fmt: str = ".3g") -> str:
    return "" if x is None or (isinstance(x, float) and not np.isfinite(x)) else format(x, fmt)


def rows_csv(result: dict, split: str, overrides: dict[str, list[str]]) -> str:
    """evaluation.csv: one line per row, every number with the split it came from."""
    head = [
        "row",
        "split",
        "overrides",
        "n_robots",
        "n_demo_sets",
        "n_trials",
        "successes",
        "rate",
        "rate_ci_lo",
        "rate_ci_hi",
        "min_robot_wilson_lo",
        "rate_demo_set_min",
        "rate_demo_set_max",
    ]
    for key in METRICS:
        head += [key, f"{key}_ci_lo", f"{key}_ci_hi"]
    head += ["peak_force_N_max", "penetration_mm_max", "interventions_mean"]
    for key, floor in FLOORS.items():
        head += [floor] + [f"{key}_over_floor{s}{c}" for s in ("", "_seated") for c in ("", "_ci_lo", "_ci_hi")]
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(head)
    for name, r in result["rows"].items():
        line = [
            name,
            split,
            " ".join(overrides.get(name, [])),
            r["n_robots"],
            r["n_demo_sets"],
            r["n_trials"],
            r["successes"],
            r["rate"],
            *r["rate_ci95"],
            r["min_robot_wilson_lo"],
            min(r["rate_per_demo_set"].values()),
            max(r["rate_per_demo_set"].values()),
        ]
        for key in METRICS:
            line += [r[key]["mean"], *r[key]["ci95"]]
        line += [r["peak_force_N_max"], r["penetration_mm_max"], r["interventions_mean"]]
        for key, floor in FLOORS.items():
            line.append(r[floor])
            for s in ("", "_seated"):
                line += [r[f"{key}_over_floor{s}"]["estimate"], *r[f"{key}_over_floor{s}"]["ci95"]]
        w.writerow(line)
    return buf.getvalue()


def comparisons_csv(result: dict, split: str) -> str:
    """comparisons.csv: one line per paired comparison."""
    head = [
        "a",
        "b",
        "split",
        "n_pairs",
        "n_robots",
        "rate_a",
        "rate_b",
        "a_only",
        "b_only",
        "p",
        "p_holm",
        "p_mcnemar_pooled",
        "p_mcnemar_clustered",
        "rate_difference",
        "rate_difference_ci_lo",
        "rate_difference_ci_hi",
    ]
    ratios = [f"ratio_{k}{s}" for k in ("dtw_force_N", "dtw_torque_Nm") for s in ("", "_seated")]
    for r in ratios:
        head += [r, f"{r}_ci_lo", f"{r}_ci_hi"]
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(head)
    for c in result["comparisons"]:
        line = [
            c["a"],
            c["b"],
            split,
            c["n_pairs"],
            c["n_robots"],
            c["rate_a"],
            c["rate_b"],
            c["a_only"],
            c["b_only"],
            c["p"],
            c["p_holm"],
            c["p_mcnemar_pooled"],
            c["p_mcnemar_clustered"],
            c["rate_difference"]["estimate"],
            *c["rate_difference"]["ci95"],
        ]
        for r in ratios:
            line += [c[r]["estimate"], *c[r]["ci95"]]
        w.writerow(line)
    return buf.getvalue()


def trials_csv(trials: list[dict]) -> str:
    """trials.csv: one line per trial (TRIAL_FIELDS)."""
    buf = io.StringIO()
    w = csv.DictWriter(buf, TRIAL_FIELDS, extrasaction="ignore", lineterminator="\n")
    w.writeheader()
    w.writerows(trials)
    return buf.getvalue()


def _span(values) -> str:
    lo, hi = _f(min(values)), _f(max(values))
    return lo if lo == hi else f"{lo}-{hi}"


def _ci(ci, fmt=".3g") -> str:
    return "[-]" if not any(np.isfinite(ci)) else f"[{_f(ci[0], fmt)}, {_f(ci[1], fmt)}]"


def _over_floor(r: dict, key: str) -> str:
    a, s = r[f"{key}_over_floor"], r[f"{key}_over_floor_seated"]
    if not np.isfinite(a["estimate"]):
        return "-"
    return f"{_f(a['estimate'])} {_ci(a['ci95'])} ({_f(s['estimate'])} {_ci(s['ci95'])})"


def markdown(result: dict, header: list[str]) -> str:
    """evaluation.md: the header lines (table, split, seeds, command), the rows and the comparisons."""
    lines = [
        *header,
        "",
        (
            "| row | rate | robot-clustered 95 % CI | min per-robot Wilson lo | rate per demo set, "
            "min-max | robots x demo sets, trials | DTW force N [CI] | DTW torque N m [CI] | "
            "peak abs F N, mean [CI] (max) | penetration max mm | DTW force / demos' floor [CI] (seated) | "
            "DTW torque / demos' floor [CI] (seated) |"
        ),
        "|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for name, r in result["rows"].items():
        per_demo = r["rate_per_demo_set"].values()
        lines.append(
            f"| {name} | {r['successes']}/{r['n_trials']} = {_f(r['rate'])} | {_ci(r['rate_ci95'])} | "
            f"{_f(r['min_robot_wilson_lo'])} | {_span(per_demo)} | "
            f"{r['n_robots']} x {r['n_demo_sets']}, {r['n_trials']} | "
            f"{_f(r['dtw_force_N']['mean'])} {_ci(r['dtw_force_N']['ci95'])} | "
            f"{_f(r['dtw_torque_Nm']['mean'])} {_ci(r['dtw_torque_Nm']['ci95'])} | "
            f"{_f(r['peak_force_N']['mean'])} {_ci(r['peak_force_N']['ci95'])} "
            f"({_f(r['peak_force_N_max'])}) | "
            f"{_f(r['penetration_mm_max'])} | {_over_floor(r, 'dtw_force_N')} | {_over_floor(r, 'dtw_torque_Nm')} |"
        )
    if result["comparisons"]:
        lines += [
            "",
            (
                "| A vs B | pairs (robots) | rate A / B | A only / B only | p (sign-flip) | p Holm | "
                "rate A - B [CI] | DTW force A/B [CI] (seated) | DTW torque A/B [CI] (seated) |"
            ),
            "|---|---|---|---|---|---|---|---|---|",
        ]
        for c in result["comparisons"]:
            ff, ft = c["ratio_dtw_force_N"], c["ratio_dtw_torque_Nm"]
            fs, ts = c["ratio_dtw_force_N_seated"], c["ratio_dtw_torque_Nm_seated"]
            lines.append(
                f"| {c['a']} vs {c['b']} | {c['n_pairs']} ({c['n_robots']}) | {_f(c['rate_a'])} / "
                f"{_f(c['rate_b'])} | {c['a_only']} / {c['b_only']} | {_f(c['p'], '.3g')} | "
                f"{_f(c['p_holm'], '.3g')} | {_f(c['rate_difference']['estimate'])} "
                f"{_ci(c['rate_difference']['ci95'])} | {_f(ff['estimate'])} {_ci(ff['ci95'])} "
                f"({_f(fs['estimate'])} {_ci(fs['ci95'])}) | {_f(ft['estimate'])} {_ci(ft['ci95'])} "
                f"({_f(ts['estimate'])} {_ci(ts['ci95'])}) |"
            )
    return "\n".join(lines) + "\n"


STATISTICS = {
    "interval": "cluster bootstrap over robots, BCa, 4000 resamples, seed 0; a rate's never narrower than "
    "the pooled Wilson",
    "robot_bound": "Wilson 95 % of each robot's own trials",
    "test": "sign-flip over robots (exact up to 20 robots with a difference)",
    "multiplicity": "Holm over this table's comparisons",
}


def write(
    out: Path, trials: list[dict], overrides: dict[str, list[str]], comparisons: list[tuple[str, str]], protocol: dict
) -> dict:
    """evaluation.md, .csv, .json, comparisons.csv and trials.csv into ``out``; ``protocol``: the split,
    seeds, command and table it came from (``split``, ``table``, ``size``, ``trials``, ``command``,
    ``robot_seeds``, ``demo_seeds``, ``description`` are shown in the markdown header)."""
    result = table(trials, list(overrides), comparisons)
    split = protocol["split"]
    doc = {
        "protocol": {**protocol, "statistics": STATISTICS},
        "rows": {n: {"split": split, "overrides": overrides[n], **r} for n, r in result["rows"].items()},
        "comparisons": [{"split": split, **c} for c in result["comparisons"]],
    }
    p = protocol
    title = f"# Evaluation table `{p['table']}` ({split} split)"
    if p.get("interim"):  # a table still running: say how much of it this is, in the title
        title += f": interim, {p['interim']}"
    header = [
        title,
        "",
        p.get("description", ""),
        "",
        (
            f"Command: `{p['command']}`; size {p['size']}; robots (robot_error.seed) {p['robot_seeds']}; "
            f"demonstration sets (demos.seed = seed) {p['demo_seeds']}; displacements: "
            f"replay.displacement.seed = {p['seed_ranges']['replay.displacement.seed']}; {p['trials']} trials per "
            f"robot. Every number below comes from the {split} split."
        ),
        "",
        (
            "Intervals: robot-clustered 95 % (cluster bootstrap, BCa); p: sign-flip test stratified by robot, "
            "Holm-adjusted within this table (docs/evaluation.md)."
        ),
    ]
    files = {
        "evaluation.json": json.dumps(doc, indent=1, default=float),
        "evaluation.csv": rows_csv(result, split, overrides),
        "comparisons.csv": comparisons_csv(result, split),
        "trials.csv": trials_csv(trials),
        "evaluation.md": markdown(result, header),
    }
    for name, text in files.items():
        _atomic_write(Path(out) / name, text.encode())
    return doc
