"""The evaluation table's files (``lfd-eval``'s output): evaluation.md, evaluation.csv, evaluation.json,
comparisons.csv and trials.csv, from the statistics of ``lfd.analysis.evaluation_table``."""

from __future__ import annotations

import csv
import io
import json
from pathlib import Path

import numpy as np

from lfd.analysis.evaluation_table import FLOORS, METRICS, TRIAL_FIELDS, table
from lfd.safe_io import atomic_write as _atomic_write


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
