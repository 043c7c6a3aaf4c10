"""The outcome statistics of a multirun with the seeds of each configuration pooled: the jobs'
per-trial tables (``analysis.per_trial`` of each summary.json) are joined, trial after trial, and
summarised by the same code as one run (``lfd.analysis.outcomes``), so every bootstrap CI is over
the pooled trials. Written by ``lfd-aggregate`` as ``aggregate_outcomes.json`` and ``.md``.
"""

from __future__ import annotations

import json
from pathlib import Path

from lfd.analysis.outcomes import concat_tables, outcome_statistics
from lfd.analysis.outcomes_md import outcomes_md
from lfd.safe_io import write_text


def pool_outcomes(keys: list[str], rows: list[dict]) -> list[dict]:
    """One record per configuration (the values of ``keys``): ``{"configuration", "jobs", "n_trials",
    "outcomes"}``, from the rows that carry a per-trial table (``_per_trial``)."""
    groups: dict[tuple, list[dict]] = {}
    for r in rows:
        if r.get("_per_trial"):
            groups.setdefault(tuple(str(r.get(k, "")) for k in keys), []).append(r)
    out = []
    for cfg, jobs in groups.items():
        table = concat_tables([j["_per_trial"] for j in jobs])
        scales = jobs[0].get("_scales")
        # each job's columns were cut with its own phase windows; one window is shown only if they agree
        windows = jobs[0].get("_windows") if all(j.get("_windows") == jobs[0].get("_windows") for j in jobs) else None
        out.append(
            {
                "configuration": dict(zip(keys, cfg)),
                "jobs": [j["job"] for j in jobs],
                "n_trials": len(table["success"]),
                "outcomes": outcome_statistics(table, scales, windows),
            }
        )
    return out


def write_pooled_outcomes(out_dir: Path, keys: list[str], rows: list[dict]) -> list[Path]:
    pooled = pool_outcomes(keys, rows)
    if not pooled:
        return []
    j = write_text(out_dir, "aggregate_outcomes.json", json.dumps(pooled, indent=1))
    md = ["# Outcome statistics, seeds pooled per configuration", ""]
    for p in pooled:
        name = ", ".join(f"{k}={v}" for k, v in p["configuration"].items()) or "all jobs"
        md += [f"# {name}: {len(p['jobs'])} jobs, {p['n_trials']} trials", ""]
        md += ["#" + line if line.startswith("## ") else line for line in outcomes_md(p["outcomes"])]
    m = write_text(out_dir, "aggregate_outcomes.md", "\n".join(md) + "\n")
    return [j, m]
