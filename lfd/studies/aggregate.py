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
import io
import json
import math
import sys
from pathlib import Path

import yaml

from lfd.artefacts import ArtefactStore
from lfd.errors import LfdError
from lfd.rundir import os_error_line
from lfd.safe_io import OutFolder, write_text
from lfd.sim.config import ReplayConfig
from lfd.studies import units
from lfd.studies.adaptation_plots import wrench_pair_from_runs
from lfd.studies.aggregate_common import _cell, _get, _md
from lfd.studies.aggregate_paired import _trials, paired, paired_md
from lfd.studies.aggregate_pooled import plot_pooled, pool, pooled_md
from lfd.studies.pooled_outcomes import write_pooled_outcomes
from lfd.summary_keys import CONFIG_RENAMED, current_key, upgrade

DEFAULT_METRICS = [
    "replay.success_rate",
    "replay.ci95",
    "replay.haptic_mismatch.torque_rmse_Nm.z",
    "placement.best_score",
    "placement.manipulability_mean",
    "regressor.rmse_vs_demos.pos_mm",
    "filter.pos_err_mm_rms",
    "replay.insertion.time_to_seat_s.estimate",
    "replay.insertion.peak_force_N.estimate",
    "replay.insertion.wrench_rmse_dtw_force_N.estimate",
    "replay.insertion.interventions.estimate",
]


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
    # a sweep made before a config key was renamed: its column under today's name, beside today's sweeps
    pairs = (o.split("=", 1) for o in overrides if "=" in o and not o.startswith("hydra"))
    return {current_key(k, CONFIG_RENAMED): v for k, v in pairs}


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
    return upgrade(s)  # a summary written before a key was renamed: read under today's keys


# the most trials one job can hold: what a config may set (replay.n_trials)
MAX_TRIALS = ReplayConfig.model_fields["n_trials"].metadata[-1].le
TRIAL_COUNTS = set(units.RATE_TRIALS.values())


def _checked(f: Path, key: str, v):
    """A figure read from a summary.json, refused in one line naming the file and key where it lies outside
    what the quantity can take (a rate outside [0, 1], a trial count that is not a whole number of at least
    1 and at most MAX_TRIALS): a crafted or damaged summary would otherwise pool to nonsense."""
    vals = v if isinstance(v, list) else [v]
    for x in vals:
        if not isinstance(x, (int, float)) or isinstance(x, bool):
            continue
        if key in TRIAL_COUNTS and not (float(x).is_integer() and 1 <= x <= MAX_TRIALS):
            _fail(f, f"{key} = {x!r}; expected a whole number of trials in [1, {MAX_TRIALS}]")
        lo, hi = units.support(key)
        if not lo <= x <= hi and not math.isnan(x):
            _fail(f, f"{key} = {x!r}; expected a value in [{lo:g}, {hi:g}]")
    return v


def collect(root: Path, metrics: list[str]) -> tuple[list[str], list[dict], list[str]]:
    """(columns, one row per job, the swept overrides) of the multirun below ``root``."""
    metrics = list(dict.fromkeys(current_key(m) for m in metrics))  # a key renamed since: its new name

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
        row["seconds"] = round(
            sum((v.get("seconds") or 0) for v in s.get("stages", {}).values() if isinstance(v, dict)), 2
        )
        for m in [*metrics, *extra]:
            row[m] = _checked(job / "summary.json", m, _get(s, m))
        # the per-trial table of the analysis stage, for the pooled outcome statistics (not a column)
        for key, path in (
            ("_per_trial", "analysis.per_trial"),
            ("_scales", "analysis.scales"),
            ("_windows", "analysis.windows"),
        ):
            row[key] = _get(s, path)
        row["_trials"] = _trials(s)  # for --paired; not a column
        rows.append(row)
    # overrides that take one value in every job are the sweep's setting, not a column
    swept = [k for k in swept if len({str(r.get(k)) for r in rows}) > 1]
    cols = list(
        dict.fromkeys(["job", *swept, *metrics, *extra, "seconds", "status"])
    )  # a swept key may also be a metric
    used = [c for c in cols if any(r.get(c) is not None for r in rows)]
    return used, rows, swept


def _shown(col: str, v) -> str:
    """A per-job cell as the markdown table shows it: rates and fractions in percent (the csv keeps 0..1)."""
    if units.in_percent(col) and isinstance(v, (int, float, list)) and not isinstance(v, bool):
        vals = v if isinstance(v, list) else [v]
        if all(isinstance(x, (int, float)) and not isinstance(x, bool) for x in vals):
            text = [units.percent(x) for x in vals]
            return "[" + ", ".join(text) + "]" if isinstance(v, list) else text[0]
    return _cell(v)


def write(
    root: Path,
    out: Path,
    cols: list[str],
    rows: list[dict],
    swept: list[str],
    metric: list[str] | str | None = None,
    metrics: list[str] | None = None,
) -> list[Path]:
    """The tidy per-job table (csv, md), the pooled table (csv, md) and the pooled plot; their paths."""
    out.mkdir(parents=True, exist_ok=True)
    metrics = [c for c in (metrics or DEFAULT_METRICS) if c in cols]
    write_text(out, "aggregate.csv", _csv(cols, [[_cell(r.get(c)) for c in cols] for r in rows]))
    md = ["| " + " | ".join(_md(c) for c in cols) + " |", "|" + "---|" * len(cols)]
    md += ["| " + " | ".join(_md(_shown(c, r.get(c))) for c in cols) + " |" for r in rows]
    write_text(out, "aggregate.md", "\n".join(md) + "\n")
    written = [out / "aggregate.csv", out / "aggregate.md"]

    keys, pooled = pool(swept, rows, metrics)
    pcols = [*keys, "jobs", "failed", "metric", "label", "unit", "n", "mean", "ci_lo", "ci_hi", "interval"]
    write_text(out, "aggregate_pooled.csv", _csv(pcols, [[_cell(r.get(c)) for c in pcols] for r in pooled]))
    write_text(out, "aggregate_pooled.md", pooled_md(keys, rows, pooled))
    written += [out / "aggregate_pooled.csv", out / "aggregate_pooled.md"]
    written += write_pooled_outcomes(out, keys, rows)

    wanted = [metric] if isinstance(metric, str) else list(metric or [])
    numeric = {r["metric"] for r in pooled}
    shown = [m for m in wanted if m in numeric] or [m for m in metrics if m in numeric][:6]
    if shown:
        sweep = "/".join(root.resolve().parts[-2:])  # multirun/<date>/<time>: the date and time say which
        written.append(plot_pooled(out / "aggregate.png", sweep, keys, pooled, shown))
    return written


def _csv(cols: list[str], rows: list[list]) -> str:
    buf = io.StringIO(newline="")
    w = csv.writer(buf)
    w.writerow(cols)
    w.writerows(rows)
    return buf.getvalue()


# what lfd-aggregate writes into its output folder: refused up front where a file it did not write is there
OUTPUTS = [
    f"aggregate{s}"
    for s in (
        ".csv",
        ".md",
        "_pooled.csv",
        "_pooled.md",
        "_outcomes.json",
        "_outcomes.md",
        ".png",
        ".pdf",
        "_paired.json",
        "_paired.md",
    )
]


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="lfd-aggregate", description=__doc__.splitlines()[0])
    ap.add_argument("dir", type=Path, help="a multirun directory (or any folder above summary.json files)")
    ap.add_argument("--metrics", nargs="+", default=DEFAULT_METRICS, help="dotted keys of summary.json")
    ap.add_argument(
        "--plot",
        nargs="+",
        default=None,
        help="metrics to plot, one panel each (default: the numeric ones of --metrics, at most 6)",
    )
    ap.add_argument("--out", type=Path, default=None, help="output folder (default: DIR)")
    ap.add_argument(
        "--paired",
        default=None,
        metavar="KEY",
        help="compare the values of this swept override trial by trial (say 'calibration'): McNemar",
    )
    ap.add_argument(
        "--baseline",
        default=None,
        metavar="VALUE",
        help="with --paired: compare each other value against this one only (say 'none'), with a wrench figure each",
    )
    a = ap.parse_args(argv)
    # a key renamed since (lfd.summary_keys): asked for by its old name, read and shown under its new one
    a.metrics = list(dict.fromkeys(current_key(m) for m in a.metrics))
    a.plot = None if a.plot is None else [current_key(m) for m in a.plot]
    if not a.dir.is_dir():
        print(f"lfd-aggregate: {a.dir}: not a folder", file=sys.stderr)
        return 2
    try:
        cols, rows, swept = collect(a.dir, a.metrics)
    except LfdError as e:
        print(f"lfd-aggregate: {e}", file=sys.stderr)
        return 2
    try:
        guard = OutFolder(a.out or a.dir)
        guard.check_all(OUTPUTS, ["aggregate_paired_wrench_*"])
        written = write(a.dir, a.out or a.dir, cols, rows, swept, a.plot, a.metrics)
    except LfdError as e:
        print(f"lfd-aggregate: {e}", file=sys.stderr)
        return 2
    except OSError as e:
        print(f"lfd-aggregate: {os_error_line(e) or e}", file=sys.stderr)
        return 2
    guard.adopt([*written, *(Path(p).with_suffix(".pdf") for p in written)])
    for p in written:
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
                    rec["wrench_figure"] = Path(
                        wrench_pair_from_runs(
                            *(a.dir / j for j in rec["example_jobs"]), out / f"aggregate_paired_wrench_{i}.png"
                        )
                    ).name
                    print(out / rec["wrench_figure"])
                except LfdError as e:  # a job without the replay's artefacts: the table stands without it
                    rec["wrench_figure"] = None
                    print(
                        f"lfd-aggregate: no wrench figure for {rec['a_value']} vs {rec['b_value']}: {e}",
                        file=sys.stderr,
                    )
        guard.adopt(
            [
                p
                for i in range(len(records))
                for p in (out / f"aggregate_paired_wrench_{i}.png", out / f"aggregate_paired_wrench_{i}.pdf")
            ]
        )
        guard.write_text("aggregate_paired.json", json.dumps(records, indent=1) + "\n")
        guard.write_text("aggregate_paired.md", paired_md(records))
        print(out / "aggregate_paired.json")
        print(paired_md(records))
    return 0


if __name__ == "__main__":
    sys.exit(main())
