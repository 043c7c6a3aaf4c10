"""``lfd-aggregate``'s numbers read right: plain tick values (no offset), one panel for two metrics that
are the same number, intervals inside the values a quantity can take (none where n is too small),
rates in percent, and one name for each quantity."""

from __future__ import annotations

import json
import math
from pathlib import Path

from lfd.studies import aggregate, aggregate_pooled, units

SCORE, MANIP, RATE = "placement.best_score", "placement.manipulability_mean", "replay.success_rate"


def _sweep(root: Path, jobs: list[tuple[list[str], dict]]) -> Path:
    for n, (overrides, summary) in enumerate(jobs):
        job = root / str(n)
        (job / ".hydra").mkdir(parents=True)
        (job / ".hydra" / "overrides.yaml").write_text("".join(f"- {o}\n" for o in overrides))
        (job / "summary.json").write_text(json.dumps(summary))
    return root


def _summary(manip: float, seconds: float, successes: int = 10, trials: int = 10) -> dict:
    return {
        "stages": {"placement": {"seconds": seconds}},
        "placement": {"best_score": manip, "manipulability_mean": manip},
        "replay": {"n_trials": trials, "success_rate": successes / trials},
    }


def test_panels_have_plain_ticks_and_twins_share_one(tmp_path):
    # two configurations whose scores differ in the 5th digit: an offset axis would read 1e-5+1.017e-1
    sweep = _sweep(
        tmp_path / "m",
        [
            ([f"cost={c}", f"seed={s}"], _summary(m + 1e-6 * s, 10.0 + s))
            for c, m in (("a", 0.10170), ("b", 0.10175))
            for s in range(3)
        ],
    )
    cols, rows, swept = aggregate.collect(sweep, aggregate.DEFAULT_METRICS)
    keys, pooled = aggregate_pooled.pool(swept, rows, aggregate.DEFAULT_METRICS)
    fig = aggregate_pooled.pooled_figure("m", keys, pooled, [RATE, SCORE, MANIP])
    fig.canvas.draw()
    axes = [ax for ax in fig.axes if ax.get_visible()]
    assert len(axes) == 2, "the score and the mean manipulability are one number here: one panel"
    assert axes[1].get_title().startswith(f"{units.label(SCORE)} = {units.label(MANIP)}")
    for ax in axes:
        assert ax.yaxis.get_major_formatter().get_offset() == "", f"offset notation on {ax.get_title()!r}"
    assert all(t.get_text().endswith("%") for t in axes[0].get_yticklabels() if t.get_text()), "a rate in percent"


def test_intervals_stay_in_the_quantitys_range_and_rates_print_in_percent(tmp_path):
    # run times of 3 jobs, 0.5 s, 0.6 s and 30 s: the plain t interval goes far below 0 s
    sweep = _sweep(
        tmp_path / "m",
        [([f"seed={s}"], _summary(0.1, t, successes=s + 8)) for s, t in enumerate((0.5, 0.6, 30.0))]
        + [(["seed=9", "cost=b"], _summary(0.1, 3.0)), (["seed=8", "cost=b"], _summary(0.1, 5.0))],
    )
    cols, rows, swept = aggregate.collect(sweep, aggregate.DEFAULT_METRICS)
    keys, pooled = aggregate_pooled.pool(swept, rows, aggregate.DEFAULT_METRICS)
    by = {(r["cost"], r["metric"]): r for r in pooled}
    three, two = by[("", "seconds")], by[("b", "seconds")]
    assert three["ci_lo"] == 0.0 and three["ci_hi"] > three["mean"] and "range [0, inf)" in three["interval"]
    assert math.isnan(two["ci_lo"]) and math.isnan(two["ci_hi"]), "no interval from 2 jobs"
    md = aggregate_pooled.pooled_md(keys, rows, pooled)
    assert "(n=2, too few for an interval)" in md and "none below n = 3 jobs" in md
    assert r"| 90% \[" in md and r"| 100% \[" in md, "pooled rates in percent (27 of 30, 20 of 20)"
    aggregate.write(sweep, sweep, cols, rows, swept)
    per_job = (sweep / "aggregate.md").read_text()
    assert "| 2 | 2 |  | 100% | 0.1 |" in per_job, "a job's success rate of 1 prints as 100%"


def test_each_quantity_has_one_definition():
    labels = [m.label for m in units.METRICS.values()]
    assert len(labels) == len(set(labels)), "two keys under one name"
    mean, largest = (units.label(f"replay.insertion.peak_force_N{k}") for k in (".estimate", "_max"))
    assert mean != largest and "mean" in mean and "largest" in largest
    assert units.support("seconds") == (0.0, math.inf) and units.support(RATE) == (0.0, 1.0)
