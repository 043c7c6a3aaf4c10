"""``lfd-aggregate DIR``: one table and one plot from a multirun's ``summary.json`` files.

Each job folder of a Hydra multirun (``multirun/<date>/<time>/<n>/``) holds the job's
``summary.json`` and ``.hydra/overrides.yaml``; the table has one row per job, the swept overrides
as its first columns and the chosen metrics after them.  A job that left no summary.json (it
crashed or was killed) is a row with status "failed"; a summary or overrides file that cannot be
read stops the command with one line naming the job.  A job folder holding an artefact of a type
lfd does not read is refused (exit 2).

Seeds are pooled per configuration: a configuration is the swept overrides other than the
seed-like ones (``seed``, ``robot_error.seed``, ``demos.seed``, ``replay.displacement.seed``, any
``*.seed``).  Rates (``replay.success_rate``) pool the trials of every job, k of n, with a Wilson
95% interval; other figures are the mean over jobs with a Student-t 95% interval; each cell says
its n and each configuration how many of its jobs failed.

Writes into DIR (or ``--out``): ``aggregate.csv`` and ``aggregate.md`` (one row per job),
``aggregate_pooled.csv`` (one row per configuration and metric) and ``aggregate_pooled.md``
(one row per configuration), ``aggregate_outcomes.json`` and ``.md`` (the replay's outcome statistics
over the pooled trials of each configuration, ``lfd.studies.pooled_outcomes``), and ``aggregate.png`` /
``aggregate.pdf`` (one panel per metric, labelled from ``lfd.studies.units``).

``--paired KEY`` (say ``--paired calibration``) compares the values of one swept override trial by
trial: jobs that differ only in KEY ran the same trials (same seeds, so the same robot and the
same displacements, which is checked), so each trial is a pair of outcomes. Per pair of values and
configuration of the other non-seed overrides, pooled over the seeds: both success rates with
Wilson intervals, the discordant counts and the exact McNemar p-value
(``lfd.analysis.proportions``), and the mean paired difference of the seat error with a t interval
over the job pairs; written to ``aggregate_paired.md`` and ``aggregate_paired.json``. The same for
the replay's insertion metrics where the summaries have them (``lfd.analysis.insertion``): the
paired difference of the peak contact force, the torque-filter interventions, the DTW-aligned
wrench RMSE and (over the trials both arms seated) the time to seat, and the ratio of the trials' wall
time and of the wall time per simulated second (what the policy costs; A's trials may run longer).
``--baseline VALUE`` (say ``--paired adaptation --baseline none``) compares every other value against that one
only, as A
against B = the baseline, and draws one trial's wrench in both arms per comparison
(``aggregate_paired_wrench_<i>.png``, ``lfd.studies.adaptation_plots``: the first trial whose
outcome differs).
"""
from __future__ import annotations

import argparse
import csv
import json
import re
import sys
from pathlib import Path

import numpy as np
import yaml
from scipy import stats

from lfd.analysis.haptics import wilson_interval
from lfd.analysis.proportions import paired_outcomes
from lfd.artefacts import ArtefactStore
from lfd.errors import LfdError
from lfd.plotting import CYCLE, pyplot, save_figure
from lfd.studies import units
from lfd.studies.adaptation_plots import wrench_pair_from_runs
from lfd.studies.pooled_outcomes import write_pooled_outcomes

DEFAULT_METRICS = [
    "replay.success_rate", "replay.ci95", "replay.haptic_mismatch.torque_rmse_Nm.z", "placement.best_score",
    "placement.manipulability_mean", "regressor.rmse_vs_demos.pos_mm", "filter.pos_err_mm_rms",
    "replay.insertion.time_to_seat_s.estimate", "replay.insertion.peak_force_N.estimate",
    "replay.insertion.wrench_rmse_dtw_force_N.estimate", "replay.insertion.interventions.estimate",
]
# per-trial numbers of a replay summary compared trial by trial under --paired: (name, key in a trial)
PAIRED_TRIAL_METRICS = (("peak_force_N", "peak_force_N"), ("interventions", "interventions"),
                        ("wrench_rmse_dtw_force_N", "wrench_rmse_dtw.force_norm_N"),
                        ("time_to_seat_s", "time_to_seat_s"), ("wall_s", "wall_s"),
                        ("wall_per_sim_s", None))  # the last: 1 / realtime_factor
RATIOS = {"wall_s", "wall_per_sim_s"}  # compared as A's total over B's (what the policy costs), not as a difference


def _get(d, dotted):
    for part in dotted.split("."):
        if not isinstance(d, dict) or part not in d:
            return None
        d = d[part]
    return d


def _fail(job: Path, what: str):
    raise LfdError(f"{job}: {what}")


def _overrides(job: Path) -> dict[str, str]:
    f = job / ".hydra" / "overrides.yaml"
    if not f.exists():
        return {}
    try:
        overrides = yaml.safe_load(f.read_text())
    except (OSError, yaml.YAMLError) as e:
        _fail(f, f"not readable YAML ({str(e).splitlines()[0]})")
    if overrides is None:
        return {}
    if not isinstance(overrides, list) or not all(isinstance(o, str) for o in overrides):
        _fail(f, "expected a list of override strings like 'key=value'")
    return dict(o.split("=", 1) for o in overrides if "=" in o and not o.startswith("hydra"))


def _summary(job: Path) -> dict | None:
    f = job / "summary.json"
    if not f.exists():
        return None
    try:
        s = json.loads(f.read_text())
    except (OSError, ValueError) as e:
        _fail(f, f"not valid JSON ({e})")
    if not isinstance(s, dict) or not isinstance(s.get("stages", {}), dict):
        _fail(f, "expected a JSON object with a 'stages' object, as lfd writes it")
    return s


def collect(root: Path, metrics: list[str]) -> tuple[list[str], list[dict], list[str]]:
    """(columns, one row per job, the swept overrides) of the multirun below ``root``."""
    def natural(p: Path):  # job folders 0, 1, 2, ..., 10 in numeric order
        return [int(x) if x.isdigit() else x for x in p.relative_to(root).parts]

    # a job: a folder with a summary.json, or one Hydra made for a job (.hydra/) that left none
    found = {f.parent for f in root.rglob("summary.json")}
    found |= {f.parent.parent for f in root.rglob(".hydra/overrides.yaml")}
    jobs = sorted(found, key=natural)
    if not jobs:
        raise LfdError(f"{root}: no summary.json below this folder; expected a multirun directory")
    # the trials behind a rate, so that pooling can weigh each job by them
    extra = [units.RATE_TRIALS[m] for m in metrics if m in units.RATE_TRIALS and units.RATE_TRIALS[m] not in metrics]
    rows, swept = [], []
    for job in jobs:
        ArtefactStore(job).check_types()
        s = _summary(job)
        ov = _overrides(job)
        for k in ov:
            if k not in swept:
                swept.append(k)
        row = {"job": str(job.relative_to(root)) or ".", **ov}
        if s is None:
            row["status"] = "failed (no summary.json)"
            rows.append(row)
            continue
        row["status"] = "ok"
        row["seconds"] = round(sum((v.get("seconds") or 0) for v in s.get("stages", {}).values()
                                   if isinstance(v, dict)), 2)
        for m in [*metrics, *extra]:
            row[m] = _get(s, m)
        # the per-trial table of the analysis stage, for the pooled outcome statistics (not a column)
        for key, path in (("_per_trial", "analysis.per_trial"), ("_scales", "analysis.scales"),
                          ("_windows", "analysis.windows")):
            row[key] = _get(s, path)
        row["_trials"] = _trials(s)  # for --paired; not a column
        rows.append(row)
    # overrides that take one value in every job are the sweep's setting, not a column
    swept = [k for k in swept if len({str(r.get(k)) for r in rows}) > 1]
    cols = list(dict.fromkeys(["job", *swept, *metrics, *extra, "seconds", "status"]))  # a swept key may also be a metric
    used = [c for c in cols if any(r.get(c) is not None for r in rows)]
    return used, rows, swept


def _trials(s: dict) -> list[tuple[bool, tuple, float | None, dict]]:
    """(success, displacement, seat error mm, {paired metric: value or None}) of each replay trial in a
    summary."""
    out = []
    for t in _get(s, "replay.trials") or []:
        if not isinstance(t, dict):
            continue
        d = t.get("displacement") or {}
        xy = _get(t, "final.xy_mm")
        seat = _get(t, "release.seat_mm")
        if seat is None and isinstance(xy, list) and len(xy) == 2:
            seat = float(np.hypot(*xy))
        extra = {name: _number(_get(t, key)) for name, key in PAIRED_TRIAL_METRICS if key}
        rtf = _number(t.get("realtime_factor"))
        extra["wall_per_sim_s"] = 1.0 / rtf if rtf else None  # compute per simulated second
        out.append((bool(t.get("success")), tuple(round(float(v), 9) for v in d.values()), seat, extra))
    return out


def _pairs_of(values: list[str], key: str, baseline: str | None) -> list[tuple[str, str]]:
    if baseline is None:
        return [(a, b) for i, a in enumerate(values) for b in values[i + 1:]]
    if baseline not in values:
        raise LfdError(f"--baseline {baseline}: not a value of {key} in this multirun (values: {', '.join(values)})")
    return [(v, baseline) for v in values if v != baseline]


def paired(swept: list[str], rows: list[dict], key: str, baseline: str | None = None) -> list[dict]:
    """Trial-by-trial comparison of the values of ``key`` (see the module doc); one record per pair of
    values and configuration of the other non-seed overrides (``baseline``: each value against it only)."""
    if key not in swept:
        raise LfdError(f"--paired {key}: not a swept override of this multirun (swept: {', '.join(swept) or 'none'})")
    others = [k for k in swept if k != key]
    groups: dict[tuple, dict[str, dict]] = {}
    for r in rows:
        if r.get("status") == "ok" and r.get("_trials"):
            groups.setdefault(tuple(str(r.get(k, "")) for k in others), {})[str(r.get(key))] = r
    values = list(dict.fromkeys(str(r.get(key)) for r in rows))
    cfg_keys = [k for k in others if not is_seed(k)]
    out = []
    for a, b in _pairs_of(values, key, baseline):
        by_cfg: dict[tuple, dict] = {}
        for g, jobs in groups.items():
            cfg = tuple(v for k, v in zip(others, g) if not is_seed(k))
            rec = by_cfg.setdefault(cfg, {"a": [], "b": [], "seat": [], "pairs": 0, "unpaired": 0, "jobs": None,
                                          **{name: [] for name, _ in PAIRED_TRIAL_METRICS}})
            if a not in jobs or b not in jobs:
                rec["unpaired"] += 1
                continue
            ta, tb = jobs[a]["_trials"], jobs[b]["_trials"]
            if len(ta) != len(tb) or any(x[1] != y[1] for x, y in zip(ta, tb)):
                rec["unpaired"] += 1  # not the same trials: no pairing
                continue
            rec["pairs"] += 1
            rec["jobs"] = rec["jobs"] or [jobs[a]["job"], jobs[b]["job"]]
            for name, _ in PAIRED_TRIAL_METRICS:  # the job pair's mean difference over the trials both have
                both = [(x[3][name], y[3][name]) for x, y in zip(ta, tb)
                        if x[3][name] is not None and y[3][name] is not None]
                if both and name in RATIOS:  # a cost: A's total over B's
                    rec[name].append(float(sum(u for u, _ in both) / sum(v for _, v in both)))
                elif both:
                    rec[name].append(float(np.mean([u - v for u, v in both])))
            rec["a"] += [x[0] for x in ta]
            rec["b"] += [y[0] for y in tb]
            if all(x[2] is not None and y[2] is not None for x, y in zip(ta, tb)):
                rec["seat"].append(float(np.mean([x[2] - y[2] for x, y in zip(ta, tb)])))
        for cfg, rec in by_cfg.items():
            if not rec["pairs"]:
                continue
            p = paired_outcomes(rec["a"], rec["b"])
            res = {**dict(zip(cfg_keys, cfg)), "key": key, "a_value": a, "b_value": b, "job_pairs": rec["pairs"],
                   "unpaired_jobs": rec["unpaired"], **p}
            if rec["seat"]:
                mean, lo, hi = t_interval(rec["seat"])
                res["seat_mm_difference"] = {"mean": mean, "ci95": [lo, hi], "n": len(rec["seat"])}
            for name, _ in PAIRED_TRIAL_METRICS:
                if rec[name]:
                    mean, lo, hi = t_interval(rec[name])
                    res[_paired_key(name)] = {"mean": mean, "ci95": [lo, hi], "n": len(rec[name])}
            res["example_jobs"] = rec["jobs"]
            out.append(res)
    return out


PAIRED_HEADS = {"peak_force_N": "peak force A - B, N", "interventions": "filter interventions A - B",
                "wrench_rmse_dtw_force_N": "wrench RMSE (DTW) A - B, N", "time_to_seat_s": "time to seat A - B, s",
                "wall_s": "trial wall time A / B", "wall_per_sim_s": "wall time per simulated s A / B"}


def _paired_key(name: str) -> str:
    return f"{name}_ratio" if name in RATIOS else f"{name}_difference"


def _diff_text(sd: dict | None, ratio: bool = False) -> str:
    if sd is None:
        return ""
    f = "{:.3f}" if ratio else "{:+.3f}"
    if np.isnan(sd["ci95"][0]):
        return f"{f.format(sd['mean'])} (n={sd['n']})"
    return f"{f.format(sd['mean'])} [{f.format(sd['ci95'][0])}, {f.format(sd['ci95'][1])}] (n={sd['n']})"


def paired_md(records: list[dict]) -> str:
    extra = [name for name, _ in PAIRED_TRIAL_METRICS if any(_paired_key(name) in r for r in records)]
    head = ["configuration", "A", "B", "pairs (jobs)", "trials", "A success [95% CI]", "B success [95% CI]",
            "A only", "B only", "McNemar p (exact)", "seat error A - B, mm [95% CI]", *(PAIRED_HEADS[n] for n in extra)]
    md = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    skip = {"key", "a_value", "b_value", "job_pairs", "unpaired_jobs", "n", "a", "b", "both", "a_only", "b_only",
            "neither", "rate_difference", "mcnemar_p", "seat_mm_difference", "example_jobs", "wrench_figure",
            *(_paired_key(n) for n, _ in PAIRED_TRIAL_METRICS)}
    for r in records:
        cfg = ", ".join(f"{k}={v}" for k, v in r.items() if k not in skip) or "all jobs"
        rate = lambda x: f"{x['rate']:.3f} [{x['ci95'][0]:.3f}, {x['ci95'][1]:.3f}]"  # noqa: E731
        cells = [cfg, f"{r['key']}={r['a_value']}", f"{r['key']}={r['b_value']}",
                 f"{r['job_pairs']}" + (f" ({r['unpaired_jobs']} unpaired)" if r["unpaired_jobs"] else ""),
                 str(r["n"]), rate(r["a"]), rate(r["b"]), str(r["a_only"]), str(r["b_only"]), f"{r['mcnemar_p']:.4g}",
                 _diff_text(r.get("seat_mm_difference")), *(_diff_text(r.get(_paired_key(n)), n in RATIOS) for n in extra)]
        md.append("| " + " | ".join(_md(c) for c in cells) + " |")
    note = ("Jobs that differ only in the paired key ran the same trials (same seeds, displacements checked); "
            "McNemar: two-sided exact binomial test of the discordant trials; intervals: Wilson 95% over trials "
            "for rates, t 95% over job pairs for the differences (each job pair's mean over its trials; the time "
            "to seat over the trials both arms seated).")
    figs = [f"- {r['wrench_figure']}: {r['key']}={r['a_value']} vs {r['b_value']}, "
            f"{', '.join(f'{k}={v}' for k, v in r.items() if k not in skip) or 'all jobs'} ({r['example_jobs'][0]} vs "
            f"{r['example_jobs'][1]})" for r in records if r.get("wrench_figure")]
    figs = ["", "One trial's wrench in both arms (the first whose outcome differs):", *figs] if figs else []
    return "\n".join(md) + "\n\n" + note + "\n" + "".join(f + "\n" for f in figs)


_MD_SPECIAL = re.compile(r"([\\|`*_\[\]<>#])")


def _md(text: str) -> str:
    """A table cell's text with markdown's special characters escaped (a ``|`` would split the cell)."""
    return _MD_SPECIAL.sub(r"\\\1", " ".join(str(text).split()))


def _cell(v) -> str:
    if isinstance(v, float):
        return f"{v:.4g}"
    if isinstance(v, list):
        return "[" + ", ".join(_cell(x) for x in v) + "]"
    return "" if v is None else str(v)


SEED_KEYS = ("seed", "robot_error.seed", "demos.seed", "replay.displacement.seed")


def is_seed(key: str) -> bool:
    """A seed-like override: repetitions of one configuration, pooled rather than told apart."""
    return key in SEED_KEYS or key.endswith(".seed")


def _number(v) -> float | None:
    return float(v) if isinstance(v, (int, float)) and not isinstance(v, bool) else None


def t_interval(values: list[float], level: float = 0.95) -> tuple[float, float, float]:
    """Mean and Student-t interval of ``values``; the interval is NaN with fewer than two values."""
    x = np.asarray(values, float)
    m = float(x.mean())
    if len(x) < 2:
        return m, float("nan"), float("nan")
    half = float(stats.t.ppf(0.5 + level / 2, len(x) - 1) * x.std(ddof=1) / np.sqrt(len(x)))
    return m, m - half, m + half


def pool(swept: list[str], rows: list[dict], metrics: list[str]) -> tuple[list[str], list[dict]]:
    """One record per (configuration, metric): the seed-like overrides are pooled.

    A configuration is the values of the swept overrides other than seeds.  A rate (see
    ``lfd.studies.units``) pools the trials of its jobs, k successes of n, with a Wilson 95%
    interval; any other number is the mean over jobs with a Student-t 95% interval (n = jobs).
    ``jobs``/``failed`` count every job of the configuration and those that left no summary.
    """
    keys = [k for k in swept if not is_seed(k)]
    groups: dict[tuple, list[dict]] = {}
    for r in rows:
        groups.setdefault(tuple(str(r.get(k, "")) for k in keys), []).append(r)
    out = []
    for cfg, jobs in groups.items():
        ok = [r for r in jobs if r.get("status") == "ok"]
        base = {**dict(zip(keys, cfg)), "jobs": len(jobs), "failed": len(jobs) - len(ok)}
        for m in [*metrics, "seconds"]:
            vals = [(r, _number(r.get(m))) for r in ok]
            vals = [(r, v) for r, v in vals if v is not None]
            if not vals:
                continue
            rec = {**base, "metric": m, "label": units.label(m), "unit": units.unit(m)}
            trials_key = units.RATE_TRIALS.get(m)
            trials = [_number(r.get(trials_key)) if trials_key else None for r, _ in vals]
            if units.is_rate(m) and all(t is not None and t > 0 for t in trials):
                n = int(sum(trials))
                k = int(round(sum(v * t for (_, v), t in zip(vals, trials))))
                lo, hi = wilson_interval(k, n)
                rec.update(n=n, mean=k / n, ci_lo=lo, ci_hi=hi, interval="Wilson 95%, n = trials")
            else:
                mean, lo, hi = t_interval([v for _, v in vals])
                rec.update(n=len(vals), mean=mean, ci_lo=lo, ci_hi=hi, interval="t 95%, n = jobs")
            out.append(rec)
    return keys, out


def _ci_text(r: dict) -> str:
    if np.isnan(r["ci_lo"]):
        return f"{r['mean']:.4g} (n={r['n']})"
    return f"{r['mean']:.4g} [{r['ci_lo']:.4g}, {r['ci_hi']:.4g}] (n={r['n']})"


def write(root: Path, out: Path, cols: list[str], rows: list[dict], swept: list[str],
          metric: list[str] | str | None = None, metrics: list[str] | None = None) -> list[Path]:
    """The tidy per-job table (csv, md), the pooled table (csv, md) and the pooled plot; their paths."""
    out.mkdir(parents=True, exist_ok=True)
    metrics = [c for c in (metrics or DEFAULT_METRICS) if c in cols]
    with open(out / "aggregate.csv", "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(cols)
        w.writerows([[_cell(r.get(c)) for c in cols] for r in rows])
    md = ["| " + " | ".join(_md(c) for c in cols) + " |", "|" + "---|" * len(cols)]
    md += ["| " + " | ".join(_md(_cell(r.get(c))) for c in cols) + " |" for r in rows]
    (out / "aggregate.md").write_text("\n".join(md) + "\n")
    written = [out / "aggregate.csv", out / "aggregate.md"]

    keys, pooled = pool(swept, rows, metrics)
    pcols = [*keys, "jobs", "failed", "metric", "label", "unit", "n", "mean", "ci_lo", "ci_hi", "interval"]
    with open(out / "aggregate_pooled.csv", "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(pcols)
        w.writerows([[_cell(r.get(c)) for c in pcols] for r in pooled])
    (out / "aggregate_pooled.md").write_text(pooled_md(keys, rows, pooled))
    written += [out / "aggregate_pooled.csv", out / "aggregate_pooled.md"]
    written += write_pooled_outcomes(out, keys, rows)

    wanted = [metric] if isinstance(metric, str) else list(metric or [])
    numeric = {r["metric"] for r in pooled}
    shown = [m for m in wanted if m in numeric] or [m for m in metrics if m in numeric][:6]
    if shown:
        sweep = "/".join(root.resolve().parts[-2:])  # multirun/<date>/<time>: the date and time say which
        written.append(plot_pooled(out / "aggregate.png", sweep, keys, pooled, shown))
    return written


def _config_name(keys: list[str], r: dict) -> str:
    return ", ".join(f"{k}={r[k]}" for k in keys) or "all jobs"


def pooled_md(keys: list[str], rows: list[dict], pooled: list[dict]) -> str:
    """Configurations as rows, one column per metric: mean [95% CI] (n)."""
    metrics = list(dict.fromkeys(r["metric"] for r in pooled))
    configs: dict[str, dict] = {}
    for r in pooled:
        configs.setdefault(_config_name(keys, r), {"jobs": r["jobs"], "failed": r["failed"]})[r["metric"]] = r
    for r in rows:  # a configuration whose every job failed has no numbers, but still a row
        if r.get("status") != "ok":
            name = _config_name(keys, {k: str(r.get(k, "")) for k in keys})
            if name not in configs:
                n = sum(1 for x in rows if _config_name(keys, {k: str(x.get(k, "")) for k in keys}) == name)
                configs[name] = {"jobs": n, "failed": n}
    head = ["configuration", "jobs", "failed", *(units.axis_label(m) for m in metrics)]
    md = ["| " + " | ".join(_md(c) for c in head) + " |", "|" + "---|" * len(head)]
    for name, c in configs.items():
        cells = [name, str(c["jobs"]), str(c["failed"]), *(_ci_text(c[m]) if m in c else "" for m in metrics)]
        md.append("| " + " | ".join(_md(x) for x in cells) + " |")
    intervals = sorted({r["interval"] for r in pooled})
    note = ("Mean [95% CI] (n) per configuration; seed-like overrides pooled. Intervals: "
            + "; ".join(intervals) + "." if intervals else "No job finished.")
    return "\n".join(md) + "\n\n" + note + "\n"


def plot_pooled(path: Path, sweep: str, keys: list[str], pooled: list[dict], shown: list[str]) -> Path:
    return save_figure(pooled_figure(sweep, keys, pooled, shown), path)


def pooled_figure(sweep: str, keys: list[str], pooled: list[dict], shown: list[str]):
    """One panel per metric: each configuration's mean with its 95% interval, n under its tick;
    titles and axis labels from ``lfd.studies.units``."""
    plt = pyplot()
    names = list(dict.fromkeys(_config_name(keys, r) for r in pooled))
    # ticks carry the values only (the swept keys are the axis label), one line per key
    by_name = {_config_name(keys, r): "\n".join(str(r[k]) for k in keys) or "all jobs" for r in pooled}
    ticks = [by_name[n] for n in names]
    crowded = sum(len(max(t.split("\n"), key=len)) for t in ticks) > 40
    ncol = min(3, len(shown))
    nrow = (len(shown) + ncol - 1) // ncol
    fig, axs = plt.subplots(nrow, ncol, figsize=(max(3.6, 0.9 * len(names) + 1.6) * ncol, 3.4 * nrow),
                            squeeze=False, layout="constrained")
    for ax in axs.flat[len(shown):]:
        ax.set_visible(False)
    for ax, m in zip(axs.flat, shown):
        recs = {_config_name(keys, r): r for r in pooled if r["metric"] == m}
        xs = [i for i, n in enumerate(names) if n in recs]
        rs = [recs[names[i]] for i in xs]
        mean = np.array([r["mean"] for r in rs])
        lo = np.array([r["ci_lo"] for r in rs])
        hi = np.array([r["ci_hi"] for r in rs])
        err = np.nan_to_num(np.stack([mean - lo, hi - mean]), nan=0.0)
        ax.errorbar(xs, mean, yerr=err, fmt="o", color=CYCLE[0], ecolor=CYCLE[0], capsize=4, ms=5)
        ns = {x: f"n={r['n']}" + (f", {r['failed']} failed" if r["failed"] else "") for x, r in zip(xs, rs)}
        labels = [f"{tick}\n({ns[i]})" if i in ns else tick for i, tick in enumerate(ticks)]
        ax.set_xticks(range(len(names)), labels, rotation=30 if crowded else 0, ha="right" if crowded else "center")
        ax.set_xlabel(" / ".join(keys) if keys else "")
        ax.set_xlim(-0.6, len(names) - 0.4)
        if units.is_rate(m):
            ax.set_ylim(-0.05, 1.05)
        ax.set_ylabel(units.axis_label(m))
        ax.set_title(units.label(m) + (" (Wilson 95% CI)" if units.is_rate(m) else " (mean, t 95% CI)"))
    fig.suptitle(f"{sweep}: seeds pooled per configuration (mean, 95% interval, n)")
    return fig


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="lfd-aggregate", description=__doc__.splitlines()[0])
    ap.add_argument("dir", type=Path, help="a multirun directory (or any folder above summary.json files)")
    ap.add_argument("--metrics", nargs="+", default=DEFAULT_METRICS, help="dotted keys of summary.json")
    ap.add_argument("--plot", nargs="+", default=None,
                    help="metrics to plot, one panel each (default: the numeric ones of --metrics, at most 6)")
    ap.add_argument("--out", type=Path, default=None, help="output folder (default: DIR)")
    ap.add_argument("--paired", default=None, metavar="KEY",
                    help="compare the values of this swept override trial by trial (say 'calibration'): McNemar")
    ap.add_argument("--baseline", default=None, metavar="VALUE",
                    help="with --paired: compare each other value against this one only (say 'none'), with a wrench figure each")
    a = ap.parse_args(argv)
    if not a.dir.is_dir():
        print(f"lfd-aggregate: {a.dir}: not a folder", file=sys.stderr)
        return 2
    try:
        cols, rows, swept = collect(a.dir, a.metrics)
    except LfdError as e:
        print(f"lfd-aggregate: {e}", file=sys.stderr)
        return 2
    for p in write(a.dir, a.out or a.dir, cols, rows, swept, a.plot, a.metrics):
        print(p)
    print((a.out or a.dir).joinpath("aggregate_pooled.md").read_text())
    if a.baseline is not None and a.paired is None:
        print("lfd-aggregate: --baseline needs --paired KEY", file=sys.stderr)
        return 2
    if a.paired is not None:
        try:
            records = paired(swept, rows, a.paired, a.baseline)
        except LfdError as e:
            print(f"lfd-aggregate: {e}", file=sys.stderr)
            return 2
        out = a.out or a.dir
        if a.baseline is not None:
            for i, rec in enumerate(records):
                try:
                    rec["wrench_figure"] = Path(wrench_pair_from_runs(
                        *(a.dir / j for j in rec["example_jobs"]), out / f"aggregate_paired_wrench_{i}.png")).name
                    print(out / rec["wrench_figure"])
                except LfdError as e:  # a job without the replay's artefacts: the table stands without it
                    rec["wrench_figure"] = None
                    print(f"lfd-aggregate: no wrench figure for {rec['a_value']} vs {rec['b_value']}: {e}", file=sys.stderr)
        (out / "aggregate_paired.json").write_text(json.dumps(records, indent=1) + "\n")
        (out / "aggregate_paired.md").write_text(paired_md(records))
        print(out / "aggregate_paired.json")
        print(paired_md(records))
    return 0


if __name__ == "__main__":
    sys.exit(main())
