"""The pooled view of a multirun for ``lfd-aggregate``: one record per (configuration, metric) with the
seed-like overrides pooled (Wilson interval for rates, Student-t otherwise), its markdown table and its
one-panel-per-metric figure.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from lfd.analysis.haptics import wilson_interval
from lfd.plotting import CYCLE, pyplot, save_figure
from lfd.studies import units
from lfd.studies.aggregate_common import MIN_T_N, _md, _number, is_seed, supported_interval


def pool(swept: list[str], rows: list[dict], metrics: list[str]) -> tuple[list[str], list[dict]]:
    """One record per (configuration, metric): the seed-like overrides are pooled.

    A configuration is the values of the swept overrides other than seeds.  A rate (see
    ``lfd.studies.units``) pools the trials of its jobs, k successes of n, with a Wilson 95%
    interval; any other number is the mean over jobs with a Student-t 95% interval (n = jobs) cut to the
    values the quantity can take (``units.support``), none below ``MIN_T_N`` jobs.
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
                mean, lo, hi, note = supported_interval([v for _, v in vals], units.support(m))
                rec.update(n=len(vals), mean=mean, ci_lo=lo, ci_hi=hi, interval=note)
            out.append(rec)
    return keys, out


def _ci_text(r: dict) -> str:
    f = units.percent if units.in_percent(r["metric"]) else "{:.4g}".format
    if np.isnan(r["ci_lo"]):
        few = ", too few for an interval" if r["n"] < MIN_T_N else ""
        return f"{f(r['mean'])} (n={r['n']}{few})"
    return f"{f(r['mean'])} [{f(r['ci_lo'])}, {f(r['ci_hi'])}] (n={r['n']})"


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
    note = (
        "Mean [95% CI] (n) per configuration; seed-like overrides pooled. Intervals: " + "; ".join(intervals) + "."
        if intervals
        else "No job finished."
    )
    return "\n".join(md) + "\n\n" + note + "\n"


def plot_pooled(path: Path, sweep: str, keys: list[str], pooled: list[dict], shown: list[str]) -> Path:
    return save_figure(pooled_figure(sweep, keys, pooled, shown), path)


def distinct_panels(keys: list[str], pooled: list[dict], shown: list[str]) -> list[list[str]]:
    """``shown`` grouped so that metrics with the same values in every configuration share one panel
    (the placement score is the mean manipulability when it scores sqrt det): [[first, its twins], ...]."""

    def values(m):
        return {_config_name(keys, r): r["mean"] for r in pooled if r["metric"] == m}

    groups: list[list[str]] = []
    for m in dict.fromkeys(shown):
        v = values(m)
        twin = next(
            (
                g
                for g in groups
                if values(g[0]).keys() == v.keys()
                and np.allclose([values(g[0])[k] for k in v], list(v.values()), rtol=1e-12, atol=0)
            ),
            None,
        )
        if twin is None:
            groups.append([m])
        else:
            twin.append(m)
    return groups


def pooled_figure(sweep: str, keys: list[str], pooled: list[dict], shown: list[str]):
    """One panel per metric (metrics equal in every configuration share one): each configuration's mean
    with its 95% interval, n under its tick; titles and axis labels from ``lfd.studies.units``, rates in
    percent, plain tick values (no offset, which would make differences in the 5th digit look large)."""
    from matplotlib.ticker import PercentFormatter

    plt = pyplot()
    panels = distinct_panels(keys, pooled, shown)
    shown = [g[0] for g in panels]
    names = list(dict.fromkeys(_config_name(keys, r) for r in pooled))
    # ticks carry the values only (the swept keys are the axis label), one line per key
    by_name = {_config_name(keys, r): "\n".join(str(r[k]) for k in keys) or "all jobs" for r in pooled}
    ticks = [by_name[n] for n in names]
    crowded = sum(len(max(t.split("\n"), key=len)) for t in ticks) > 40
    ncol = min(3, len(shown))
    nrow = (len(shown) + ncol - 1) // ncol
    fig, axs = plt.subplots(
        nrow, ncol, figsize=(max(3.6, 0.9 * len(names) + 1.6) * ncol, 3.4 * nrow), squeeze=False, layout="constrained"
    )
    for ax in axs.flat[len(shown) :]:
        ax.set_visible(False)
    for ax, group in zip(axs.flat, panels):
        m = group[0]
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
        if units.in_percent(m):
            ax.set_ylim(-0.05, 1.05)
            ax.yaxis.set_major_formatter(PercentFormatter(xmax=1.0))
        else:
            ax.ticklabel_format(axis="y", useOffset=False)
        ax.set_ylabel(units.axis_label(m))
        title = " = ".join(units.label(g) for g in group)
        ax.set_title(title + (" (Wilson 95% CI)" if units.is_rate(m) else " (mean, t 95% CI)"), wrap=True)
    fig.suptitle(f"{sweep}: seeds pooled per configuration (mean, 95% interval, n)")
    return fig
