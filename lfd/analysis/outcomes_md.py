"""The outcome statistics (``lfd.analysis.outcomes``) as markdown: the report's "What decides
success" and "Haptic signatures" sections, and the pooled file of ``lfd-aggregate``."""

from __future__ import annotations

# what the lines call the parts where no task names them (a pool of jobs may hold several tasks)
PARTS = ("held part", "fixed part")


def _num(v, fmt: str = "{:.3g}") -> str:
    return "-" if v is None else fmt.format(v)


def ci_text(d: dict | None, fmt: str = "{:.3g}") -> str:
    """``estimate [lo, hi] (n)`` of a bootstrap record."""
    if not d or d.get("estimate") is None:
        return "-"
    lo, hi = d.get("ci95") or [None, None]
    n = d.get("n")
    n = "/".join(str(x) for x in n) if isinstance(n, list) else n
    ci = "" if lo is None else f" [{fmt.format(lo)}, {fmt.format(hi)}]"
    return f"{fmt.format(d['estimate'])}{ci} (n={n})"


def _levels_md(title: str, rows: list[dict]) -> list[str]:
    if not rows:
        return []
    cells = []
    for r in rows:
        where = _num(r["from"], "{:+.3g}") if r["from"] == r["to"] else f"{r['from']:.3g}-{r['to']:.3g}"
        rate = "-" if r["rate"] is None else f"{r['successes']}/{r['n']} [{r['ci95'][0]:.2f}, {r['ci95'][1]:.2f}]"
        cells.append(f"{where}: {rate}")
    return [f"- {title}: " + "; ".join(cells)]


def outcomes_md(out: dict, extra: dict | None = None, parts: tuple[str, str] = PARTS) -> list[str]:
    """Markdown lines of one outcome record (``outcome_statistics``); ``extra``: the analysis section
    (seating bias, phase-aligned comparison, notes) when this is one run's report; ``parts``: what the
    task calls its held and its fixed part (``task.held_name``, ``fixed_name``)."""
    extra = extra or {}
    held, fixed = parts
    md = [
        "## What decides success",
        "",
        f"{out['successes']} of {out['n_trials']} trials seated. Success vs displacement "
        f"({out['success_vs_displacement']['mode']}; k/n [Wilson 95%]):",
        "",
    ]
    sv = out["success_vs_displacement"]
    for axis, unit in (("x", "dx mm"), ("y", "dy mm"), ("yaw", "dyaw deg"), ("combined", sv.get("combined_unit", ""))):
        md += _levels_md(f"{axis} ({unit})", sv.get(axis) or [])
    att = out["attribution"]
    md += [
        "",
        "Attribution (AUC of |c| for failure: 1 = failures have larger |c|, 0.5 = no effect; bootstrap 95% CI; "
        "logistic c50 = |c| at 50 % success):",
        "",
        "| component | AUC abs | AUC signed | c50 | joint b per SD |",
        "|---|---|---|---|---|",
    ]
    joint = (att.get("joint_logistic") or {}).get("per_sd", {})
    for name, a in att["components"].items():
        lg = a.get("logistic") or {}
        c50 = _num(lg.get("c50")) + (" (separated)" if lg.get("separated") else "")
        md.append(
            f"| {name} | {ci_text(a['auc_abs'], '{:.2f}')} | {ci_text(a['auc_signed'], '{:.2f}')} | {c50} | "
            f"{_num(joint.get(name), '{:+.2f}')} |"
        )
    md += ["", f"Decisive component: {att.get('decisive')}."]
    fp = out.get("final_position") or {}
    if fp:
        md += [
            "",
            f"Final {held} position in {{R}} (mean, bootstrap 95% CI): "
            + "; ".join(f"{k}: all {ci_text(v['all'])}, seated {ci_text(v['seated'])}" for k, v in fp.items()),
        ]
    sb = extra.get("seating_bias")
    if sb:

        def pose(p):
            return ", ".join(f"{k} {ci_text(v)}" for k, v in p.items())

        md += [
            "",
            f"Reference at the seating moment (t = {sb['t_seat_s']:.2f} s, {sb['n_demos']} demonstrations) "
            f"against the true {fixed}:",
            "",
            f"- gripper bias (reference - true demonstrated gripper): {pose(sb['gripper_bias'])}",
            f"- {held} bias ({held} in the reference's grasp - {fixed} centre): {pose(sb['held_bias'])}",
            f"- the demonstrations' own {held}: {pose(sb['demos_held'])}",
        ]
    md += [
        "",
        "## Haptic signatures",
        "",
        "Per-trial statistics, mean of seated / not seated trials, difference and AUC (seated vs not), "
        "bootstrap 95% CI.",
        "",
        "| statistic | seated | not seated | difference | AUC seated |",
        "|---|---|---|---|---|",
    ]
    tz = out.get("tau_z") or {}
    land = out.get("landing") or {}
    rows = [
        (k, tz.get(k))
        for k in ("twist_mean_abs_Mz", "twist_peak_abs_Mz", "trial_peak_abs_Mz", "outside_twist_peak_abs_Mz")
    ] + [("landing_min_Fz", land.get("landing_min_Fz"))]
    for name, g in rows:
        if g:
            md.append(
                f"| {name} | {ci_text(g['seated'])} | {ci_text(g['not_seated'])} | {ci_text(g['difference'])} | "
                f"{ci_text(g['auc_seated'], '{:.2f}')} |"
            )
    if tz.get("note"):
        md += ["", tz["note"] + "."]
    if land:
        w = land.get("window_s")
        where = f"window {w[0]:.2f}-{w[1]:.2f} s" if w else "each job's own window"
        md += [
            "",
            f"Landing ({where}): share of failures with "
            f"F_z <= -10 N {ci_text(land['failures_at_or_below_-10N'], '{:.2f}')}; sign(M_x) = -sign({held} y) in "
            f"{ci_text(land['mx_gives_side_y']['all'], '{:.2f}')} of trials in contact "
            f"(failures {ci_text(land['mx_gives_side_y']['failures'], '{:.2f}')}); sign(M_y) = sign({held} x) in "
            f"{ci_text(land['my_gives_side_x']['all'], '{:.2f}')}.",
        ]
    pa = extra.get("phase_aligned")
    if pa:
        md += [
            "",
            "Demonstration vs replay wrench per phase (RMSE, mean over trials; on the clock / after DTW):",
            "",
            "| phase | F_z [N] | M_x [N m] | M_z [N m] |",
            "|---|---|---|---|",
        ]
        for ph, r in pa["clock"].items():
            d = (pa.get("dtw") or {}).get(ph, {})
            md.append(
                f"| {ph} | {r['Fz']:.3g} / {_num(d.get('Fz'))} | {r['Mx']:.3g} / {_num(d.get('Mx'))} | "
                f"{r['Mz']:.3g} / {_num(d.get('Mz'))} |"
            )
    if extra.get("notes"):  # a blank line first: a list right under a table would be read as its rows
        md += [""] + [f"- note: {n}" for n in extra["notes"]]
    return md + [""]


def section_md(section: dict, parts: tuple[str, str] = PARTS) -> list[str]:
    """The report's lines for the analysis section of one run (empty without a replay)."""
    if not section or not section.get("outcomes"):
        return []
    return outcomes_md(section["outcomes"], section, parts)
