"""``lfd-aggregate`` pools the seeds of each configuration: Wilson intervals over the pooled trials
of a rate, Student-t intervals over jobs for other numbers, n and failed jobs per cell, labels
and units from the units table on the plot and in the table."""

from __future__ import annotations

import csv
import json
import math
import subprocess
from pathlib import Path

import numpy as np
from PIL import Image
from scipy import stats

from lfd.analysis.haptics import wilson_interval
from lfd.studies import aggregate, aggregate_pooled, units
from tests.reliability.conftest import LFD

RMSE = "regressor.rmse_vs_demos.pos_mm"
RATE = "replay.success_rate"


def _job(sweep: Path, n: int, summary: dict | None, overrides: list[str]) -> None:
    """A job folder as a Hydra multirun leaves it: <sweep>/<n>/.hydra/overrides.yaml + summary.json."""
    job = sweep / str(n)
    (job / ".hydra").mkdir(parents=True)
    (job / ".hydra" / "overrides.yaml").write_text("".join(f"- {o}\n" for o in overrides))
    if summary is not None:
        (job / "summary.json").write_text(json.dumps(summary, indent=1))


def _summary(real: dict, rmse_mm: float, successes: int, trials: int) -> dict:
    """The real run's summary.json with the figures of merit this test pools, as the stages write them."""
    s = json.loads(json.dumps(real))
    s["regressor"]["rmse_vs_demos"]["pos_mm"] = rmse_mm
    s["replay"] = {
        "n_trials": trials,
        "success_rate": successes / trials,
        "ci95": list(wilson_interval(successes, trials)),
    }
    s["stages"]["replay"] = {"seconds": 1.0, "cached": False}
    return s


def _sweep(finished_run, tmp_path) -> Path:
    real = finished_run["summary"]
    sweep = tmp_path / "multirun" / "2026-12-15" / "10-00-00"
    # configuration K=4: three seeds, 7 + 8 + 9 of 10 trials; configuration K=6: one seed ran, one crashed
    _job(sweep, 0, _summary(real, 1.0, 7, 10), ["regressor.n_components=4", "seed=0"])
    _job(sweep, 1, _summary(real, 2.0, 8, 10), ["regressor.n_components=4", "seed=1"])
    _job(sweep, 2, _summary(real, 3.0, 9, 10), ["regressor.n_components=4", "seed=2"])
    _job(sweep, 3, _summary(real, 5.0, 2, 4), ["regressor.n_components=6", "seed=0"])
    _job(sweep, 4, None, ["regressor.n_components=6", "seed=1"])
    return sweep


def test_seeds_are_pooled_with_wilson_and_t_intervals(finished_run, tmp_path):
    sweep = _sweep(finished_run, tmp_path)
    r = subprocess.run([LFD + "-aggregate", str(sweep)], capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    with open(sweep / "aggregate.csv") as f:
        tidy = list(csv.DictReader(f))
    assert len(tidy) == 5 and [t["seed"] for t in tidy] == ["0", "1", "2", "0", "1"], "one row per job, seed kept"
    assert tidy[4]["status"] == "failed (no summary.json)"
    with open(sweep / "aggregate_pooled.csv") as f:
        pooled = {(p["regressor.n_components"], p["metric"]): p for p in csv.DictReader(f)}
    assert all("seed" not in key for key in next(iter(pooled.values()))), "the seed is pooled, not a column"

    rate4 = pooled[("4", RATE)]
    lo, hi = wilson_interval(24, 30)
    assert int(rate4["n"]) == 30 and float(rate4["mean"]) == 0.8, "k and n are the trials of all three seeds"
    assert math.isclose(float(rate4["ci_lo"]), lo, rel_tol=1e-3) and math.isclose(
        float(rate4["ci_hi"]), hi, rel_tol=1e-3
    )
    assert rate4["jobs"] == "3" and rate4["failed"] == "0" and rate4["interval"].startswith("Wilson")

    rmse4 = pooled[("4", RMSE)]
    half = stats.t.ppf(0.975, 2) * np.std([1.0, 2.0, 3.0], ddof=1) / math.sqrt(3)
    assert int(rmse4["n"]) == 3 and float(rmse4["mean"]) == 2.0
    assert math.isclose(float(rmse4["ci_hi"]) - 2.0, half, rel_tol=1e-3) and rmse4["unit"] == "mm"
    assert rmse4["label"] == "mean vs demos"

    rate6 = pooled[("6", RATE)]
    assert rate6["jobs"] == "2" and rate6["failed"] == "1" and int(rate6["n"]) == 4, "the crashed job counts as failed"
    assert pooled[("6", RMSE)]["ci_lo"] == "nan", "one value has no t interval"

    md = (sweep / "aggregate_pooled.md").read_text()
    assert "| regressor.n\\_components=4 | 3 | 0 |" in md and "| regressor.n\\_components=6 | 2 | 1 |" in md
    assert r"mean vs demos \[mm\]" in md and "success rate" in md and RMSE not in md  # brackets escaped for markdown
    assert f"80% \\[{units.percent(lo)}, {units.percent(hi)}\\] (n=30)" in md, (
        "mean [Wilson 95% CI] (n) in a cell, in %"
    )
    png, pdf = sweep / "aggregate.png", sweep / "aggregate.pdf"
    assert pdf.read_bytes()[:5] == b"%PDF-" and min(Image.open(png).info["dpi"]) >= 199


def test_plot_labels_come_from_the_units_table(finished_run, tmp_path):
    sweep = _sweep(finished_run, tmp_path)
    cols, rows, swept = aggregate.collect(sweep, aggregate.DEFAULT_METRICS)
    keys, pooled = aggregate_pooled.pool(swept, rows, aggregate.DEFAULT_METRICS)
    assert keys == ["regressor.n_components"]
    fig = aggregate_pooled.pooled_figure(sweep.name, keys, pooled, [RATE, RMSE])
    rate_ax, rmse_ax = fig.axes[:2]
    assert rate_ax.get_ylabel() == "success rate" and "Wilson" in rate_ax.get_title()
    assert rmse_ax.get_ylabel() == "mean vs demos [mm]" == units.axis_label(RMSE)
    assert all("." not in ax.get_ylabel() for ax in fig.axes), "no raw summary keys on an axis"
    assert [t.get_text() for t in rmse_ax.get_xticklabels()] == ["4\n(n=3)", "6\n(n=1, 1 failed)"], (
        "each point says its n"
    )
    assert rmse_ax.get_xlabel() == "regressor.n_components"
