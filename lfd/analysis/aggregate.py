"""``lfd-aggregate DIR``: one table and one plot from a multirun's ``summary.json`` files.

Each job folder of a Hydra multirun (``multirun/<date>/<time>/<n>/``) holds the job's
``summary.json`` and ``.hydra/overrides.yaml``; the table has one row per job, the swept overrides
as its first columns and the chosen metrics after them.  A job that left no summary.json (it
crashed or was killed) is a row with status "failed"; a summary or overrides file that cannot be
read stops the command with one line naming the job.  A job folder holding an artefact of a type
lfd does not read is refused (exit 2).  Writes ``aggregate.csv``, ``aggregate.md``
and ``aggregate.png`` into DIR (or ``--out``).
"""
from __future__ import annotations

import argparse
import csv
import json
import re
import sys
from pathlib import Path

import yaml

from lfd.artefacts import ArtefactStore
from lfd.errors import LfdError
from lfd.plotting import pyplot, save_figure

DEFAULT_METRICS = [
    "replay.success_rate", "replay.ci95", "replay.haptic_mismatch.torque_rmse_Nm.z", "placement.best_score",
    "placement.manipulability_mean", "regressor.rmse_vs_demos.pos_mm", "filter.pos_err_mm_rms",
]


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


def collect(root: Path, metrics: list[str]) -> tuple[list[str], list[dict]]:
    def natural(p: Path):  # job folders 0, 1, 2, ..., 10 in numeric order
        return [int(x) if x.isdigit() else x for x in p.relative_to(root).parts]

    # a job: a folder with a summary.json, or one Hydra made for a job (.hydra/) that left none
    found = {f.parent for f in root.rglob("summary.json")}
    found |= {f.parent.parent for f in root.rglob(".hydra/overrides.yaml")}
    jobs = sorted(found, key=natural)
    if not jobs:
        raise LfdError(f"{root}: no summary.json below this folder; expected a multirun directory")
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
        for m in metrics:
            row[m] = _get(s, m)
        rows.append(row)
    # overrides that take one value in every job are the sweep's setting, not a column
    swept = [k for k in swept if len({str(r.get(k)) for r in rows}) > 1]
    cols = list(dict.fromkeys(["job", *swept, *metrics, "seconds", "status"]))  # a swept key may also be a metric
    used = [c for c in cols if any(r.get(c) is not None for r in rows)]
    return used, rows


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


def write(root: Path, out: Path, cols: list[str], rows: list[dict], metric: str | None) -> list[Path]:
    out.mkdir(parents=True, exist_ok=True)
    with open(out / "aggregate.csv", "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(cols)
        w.writerows([[_cell(r.get(c)) for c in cols] for r in rows])
    md = ["| " + " | ".join(_md(c) for c in cols) + " |", "|" + "---|" * len(cols)]
    md += ["| " + " | ".join(_md(_cell(r.get(c))) for c in cols) + " |" for r in rows]
    (out / "aggregate.md").write_text("\n".join(md) + "\n")
    written = [out / "aggregate.csv", out / "aggregate.md"]
    metric = metric or next((c for c in cols if c in DEFAULT_METRICS
                             and any(isinstance(r.get(c), (int, float)) for r in rows)), None)
    if metric:
        plt = pyplot()

        swept = [c for c in cols if c not in DEFAULT_METRICS and c not in ("job", "seconds", "status", metric)]
        labels = [", ".join(f"{k}={r.get(k)}" for k in swept) or r["job"] for r in rows]
        vals = [r.get(metric) if isinstance(r.get(metric), (int, float)) else float("nan") for r in rows]
        fig, ax = plt.subplots(figsize=(max(4, 1.2 * len(rows)), 3.5))
        yerr = None
        if metric == "replay.success_rate" and all(isinstance(r.get("replay.ci95"), list) for r in rows):
            yerr = [[v - r["replay.ci95"][0] for v, r in zip(vals, rows)], [r["replay.ci95"][1] - v for v, r in zip(vals, rows)]]
        ax.bar(range(len(rows)), vals, yerr=yerr, capsize=4, color="tab:blue")
        ax.set_xticks(range(len(rows)), labels, rotation=30, ha="right", fontsize=8)
        ax.set_ylabel(metric)
        ax.set_title(f"{root.name}: {metric}" + (" (Wilson 95% CI)" if yerr else ""))
        save_figure(fig, out / "aggregate.png", dpi=120)
        written.append(out / "aggregate.png")
    return written


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="lfd-aggregate", description=__doc__.splitlines()[0])
    ap.add_argument("dir", type=Path, help="a multirun directory (or any folder above summary.json files)")
    ap.add_argument("--metrics", nargs="+", default=DEFAULT_METRICS, help="dotted keys of summary.json")
    ap.add_argument("--plot", default=None, help="metric to plot (default: the first numeric default metric)")
    ap.add_argument("--out", type=Path, default=None, help="output folder (default: DIR)")
    a = ap.parse_args(argv)
    if not a.dir.is_dir():
        print(f"lfd-aggregate: {a.dir}: not a folder", file=sys.stderr)
        return 2
    try:
        cols, rows = collect(a.dir, a.metrics)
    except LfdError as e:
        print(f"lfd-aggregate: {e}", file=sys.stderr)
        return 2
    for p in write(a.dir, a.out or a.dir, cols, rows, a.plot):
        print(p)
    print((a.out or a.dir).joinpath("aggregate.md").read_text())
    return 0


if __name__ == "__main__":
    sys.exit(main())
