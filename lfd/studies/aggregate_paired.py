"""The paired comparison of ``lfd-aggregate --paired KEY``: the trials of jobs that differ only in KEY
compared trial by trial (McNemar on the outcomes, t intervals on the per-pair differences or ratios of
the per-trial metrics), and its markdown table.
"""

from __future__ import annotations

import numpy as np

from lfd.analysis.proportions import paired_outcomes
from lfd.errors import LfdError
from lfd.studies.aggregate_common import _get, _md, _number, is_seed, t_interval

# per-trial numbers of a replay summary compared trial by trial under --paired: (name, key in a trial)
PAIRED_TRIAL_METRICS = (
    ("peak_force_N", "peak_force_N"),
    ("interventions", "interventions"),
    ("wrench_rmse_dtw_force_N", "wrench_rmse_dtw.force_norm_N"),
    ("time_to_seat_s", "time_to_seat_s"),
    ("wall_s", "wall_s"),
    ("wall_per_sim_s", None),
)  # the last: 1 / realtime_factor


RATIOS = {"wall_s", "wall_per_sim_s"}  # compared as A's total over B's (what the policy costs), not as a difference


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
        return [(a, b) for i, a in enumerate(values) for b in values[i + 1 :]]
    if baseline not in values:
        raise LfdError(f"--baseline {baseline}: not a value of {key} in this multirun (values: {', '.join(values)})")
    return [(v, baseline) for v in values if v != baseline]


def paired(swept: list[str], rows: list[dict], key: str, baseline: str | None = None) -> list[dict]:
    """Trial-by-trial comparison of the values of ``key`` (see ``lfd.studies.aggregate``); one record per pair of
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
            rec = by_cfg.setdefault(
                cfg,
                {
                    "a": [],
                    "b": [],
                    "seat": [],
                    "pairs": 0,
                    "unpaired": 0,
                    "jobs": None,
                    **{name: [] for name, _ in PAIRED_TRIAL_METRICS},
                },
            )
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
                both = [
                    (x[3][name], y[3][name])
                    for x, y in zip(ta, tb)
                    if x[3][name] is not None and y[3][name] is not None
                ]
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
            res = {
                **dict(zip(cfg_keys, cfg)),
                "key": key,
                "a_value": a,
                "b_value": b,
                "job_pairs": rec["pairs"],
                "unpaired_jobs": rec["unpaired"],
                **p,
            }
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


PAIRED_HEADS = {
    "peak_force_N": "peak force A - B, N",
    "interventions": "filter interventions A - B",
    "wrench_rmse_dtw_force_N": "wrench RMSE (DTW) A - B, N",
    "time_to_seat_s": "time to seat A - B, s",
    "wall_s": "trial wall time A / B",
    "wall_per_sim_s": "wall time per simulated s A / B",
}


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
    head = [
        "configuration",
        "A",
        "B",
        "pairs (jobs)",
        "trials",
        "A success [95% CI]",
        "B success [95% CI]",
        "A only",
        "B only",
        "McNemar p (exact)",
        "seat error A - B, mm [95% CI]",
        *(PAIRED_HEADS[n] for n in extra),
    ]
    md = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    skip = {
        "key",
        "a_value",
        "b_value",
        "job_pairs",
        "unpaired_jobs",
        "n",
        "a",
        "b",
        "both",
        "a_only",
        "b_only",
        "neither",
        "rate_difference",
        "mcnemar_p",
        "seat_mm_difference",
        "example_jobs",
        "wrench_figure",
        *(_paired_key(n) for n, _ in PAIRED_TRIAL_METRICS),
    }
    for r in records:
        cfg = ", ".join(f"{k}={v}" for k, v in r.items() if k not in skip) or "all jobs"
        rate = lambda x: f"{x['rate']:.3f} [{x['ci95'][0]:.3f}, {x['ci95'][1]:.3f}]"  # noqa: E731
        cells = [
            cfg,
            f"{r['key']}={r['a_value']}",
            f"{r['key']}={r['b_value']}",
            f"{r['job_pairs']}" + (f" ({r['unpaired_jobs']} unpaired)" if r["unpaired_jobs"] else ""),
            str(r["n"]),
            rate(r["a"]),
            rate(r["b"]),
            str(r["a_only"]),
            str(r["b_only"]),
            f"{r['mcnemar_p']:.4g}",
            _diff_text(r.get("seat_mm_difference")),
            *(_diff_text(r.get(_paired_key(n)), n in RATIOS) for n in extra),
        ]
        md.append("| " + " | ".join(_md(c) for c in cells) + " |")
    note = (
        "Jobs that differ only in the paired key ran the same trials (same seeds, displacements checked); "
        "McNemar: two-sided exact binomial test of the discordant trials; intervals: Wilson 95% over trials "
        "for rates, t 95% over job pairs for the differences (each job pair's mean over its trials; the time "
        "to seat over the trials both arms seated)."
    )
    figs = [
        f"- {r['wrench_figure']}: {r['key']}={r['a_value']} vs {r['b_value']}, "
        f"{', '.join(f'{k}={v}' for k, v in r.items() if k not in skip) or 'all jobs'} ({r['example_jobs'][0]} vs "
        f"{r['example_jobs'][1]})"
        for r in records
        if r.get("wrench_figure")
    ]
    figs = ["", "One trial's wrench in both arms (the first whose outcome differs):", *figs] if figs else []
    return "\n".join(md) + "\n\n" + note + "\n" + "".join(f + "\n" for f in figs)
