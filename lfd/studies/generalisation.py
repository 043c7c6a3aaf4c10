"""``python -m lfd.studies.generalisation DIR``: success per situation level and regressor, from a multirun.

Reads every ``summary.json`` below DIR whose replay ran in drawn situations (``replay.situations``;
``+experiment=generalisation``) and pools the trials per (regressor, held_mm, held_yaw_deg,
fixed_mm, fixed_yaw_deg, what the robot observed), split into trials inside the demonstrations' spread and
beyond it (extrapolation; each trial's ``within_demonstrated``). Per row: seated k of the feasible n with a
Wilson 95% interval, the infeasible situations (not counted as failures), the mean in-hand offset at
the release over the seated trials, the haptic mismatch (tau_z RMSE against the demonstrations' mean, mean
over the jobs).
Writes ``generalisation.md``, ``generalisation.json`` and ``generalisation.png`` (success vs the held part's
displacement with Wilson intervals, one line per regressor, one panel per yaw and fixed-part level) into DIR.
"""

from __future__ import annotations

import json
import sys
from collections import defaultdict
from pathlib import Path

import numpy as np

from lfd.analysis.haptics import wilson_interval
from lfd.errors import LfdError
from lfd.plotting import legend_below, pyplot, save_figure
from lfd.summary_keys import upgrade

LEVEL = ("held_mm", "held_yaw_deg", "fixed_mm", "fixed_yaw_deg")


def rows(root: Path) -> list[dict]:
    """One row per (regressor, level, inside/beyond), trials pooled over the jobs."""
    pooled: dict = defaultdict(lambda: {"k": 0, "n": 0, "infeasible": 0, "hand": [], "tau_z": [], "jobs": 0})
    found = 0
    for f in sorted(Path(root).rglob("summary.json")):
        try:
            rep = upgrade(json.loads(f.read_text())).get("replay") or {}  # older keys and labels: today's names
        except (OSError, ValueError) as e:
            raise LfdError(f"{f}: not readable ({e}); expected a run's summary.json") from None
        sit = rep.get("situations")
        if not sit:
            continue
        found += 1
        tau = ((rep.get("haptic_mismatch") or {}).get("torque_rmse_Nm") or {}).get("z")
        seen = set()
        for t in sit["trials"]:
            where = {True: "inside", False: "beyond", None: "unknown"}[t.get("within_demonstrated")]
            # summaries before replay.situations.observe_displacement: the mocap saw the displacement too
            observed = (sit.get("perception") or {}).get("label", "held part + displacement; uses it (older summary)")
            key = (sit["regressor"], *(float(sit[k]) for k in LEVEL), where, observed)
            r = pooled[key]
            if key not in seen:
                seen.add(key)
                r["jobs"] += 1
                if tau is not None:
                    r["tau_z"].append(float(tau))
            if not t["feasible"]:
                r["infeasible"] += 1
                continue
            r["n"] += 1
            r["k"] += int(bool(t.get("success")))
            if "in_hand_mm" in t and t.get("success"):  # a missed box is not in the hand
                r["hand"].append(float(t["in_hand_mm"]))
    if not found:
        raise LfdError(
            f"{root}: no summary.json with replay.situations below this folder; expected a multirun of "
            "+experiment=generalisation"
        )
    out = []
    for key in sorted(pooled, key=lambda k: (k[5], k[0], *k[1:5], k[6])):
        r = pooled[key]
        lo, hi = wilson_interval(r["k"], r["n"])
        out.append(
            {
                "regressor": key[0],
                **dict(zip(LEVEL, key[1:5])),
                "where": key[5],
                "observes": key[6],
                "successes": r["k"],
                "n": r["n"],
                "success_rate": r["k"] / r["n"] if r["n"] else None,
                "ci95": [lo, hi],
                "infeasible": r["infeasible"],
                "jobs": r["jobs"],
                "in_hand_mm_seated": float(np.mean(r["hand"])) if r["hand"] else None,
                "torque_rmse_z_Nm": float(np.mean(r["tau_z"])) if r["tau_z"] else None,
            }
        )
    return out


def markdown(table: list[dict]) -> str:
    f = lambda v, fmt: "-" if v is None else format(v, fmt)  # noqa: E731
    lines = []
    for where, title in (
        ("inside", "Inside the demonstrated spread"),
        ("beyond", "Beyond it (extrapolation)"),
        ("unknown", "Demonstrated spread unknown"),
    ):
        sel = [r for r in table if r["where"] == where]
        if not sel:
            continue
        lines += [
            f"### {title}",
            "",
            "| regressor | held mm | held yaw deg | fixed mm | fixed yaw deg | observes | seated | rate | "
            "95% CI | infeasible | in-hand mm (seated) | tau_z RMSE N m |",
            "|---|---|---|---|---|---|---|---|---|---|---|---|",
        ]
        for r in sel:
            lines.append(
                f"| {r['regressor']} | {r['held_mm']:g} | {r['held_yaw_deg']:g} | {r['fixed_mm']:g} | "
                f"{r['fixed_yaw_deg']:g} | {r['observes']} | {r['successes']}/{r['n']} | "
                f"{f(r['success_rate'], '.0%')} | "
                f"[{r['ci95'][0]:.2f}, {r['ci95'][1]:.2f}] | {r['infeasible']} | "
                f"{f(r['in_hand_mm_seated'], '.2f')} | {f(r['torque_rmse_z_Nm'], '.3f')} |"
            )
        lines.append("")
    return "\n".join(lines)


def figure(table: list[dict], path: Path) -> Path:
    """Success vs the held part's displacement per regressor (and what it observed, where the runs differ in
    it); one panel per (held yaw, fixed part's move)."""
    plt = pyplot()
    panels = sorted({(r["held_yaw_deg"], r["fixed_mm"]) for r in table})
    fig, axes = plt.subplots(
        1, len(panels), figsize=(3.6 * len(panels), 3.4), squeeze=False, sharey=True, layout="constrained"
    )
    handles = {}
    one_view = len({r["observes"] for r in table}) == 1
    line = (lambda r: r["regressor"]) if one_view else (lambda r: f"{r['regressor']} ({r['observes']})")
    regs = sorted({line(r) for r in table})
    colours = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    style = {
        reg: (colours[i % len(colours)], "osD^v"[i % 5], 0.6 * (i - (len(regs) - 1) / 2)) for i, reg in enumerate(regs)
    }
    for ax, (yaw, rec) in zip(axes[0], panels):
        for reg in regs:
            pts: dict = defaultdict(lambda: [0, 0])
            for r in table:
                if line(r) == reg and r["held_yaw_deg"] == yaw and r["fixed_mm"] == rec and r["n"]:
                    pts[r["held_mm"]][0] += r["successes"]
                    pts[r["held_mm"]][1] += r["n"]
            if not pts:
                continue
            x = np.array(sorted(pts))
            k = np.array([pts[v][0] for v in x])
            n = np.array([pts[v][1] for v in x])
            ci = np.array([wilson_interval(int(a), int(b)) for a, b in zip(k, n)])
            c, mk, dx = style[reg]  # one colour and marker per regressor in every panel, nudged apart in x
            (h,) = ax.plot(x + dx, k / n, marker=mk, ls="-", color=c, label=reg)
            ax.errorbar(x + dx, k / n, yerr=[k / n - ci[:, 0], ci[:, 1] - k / n], fmt="none", ecolor=c, capsize=3)
            handles[reg] = h
        ax.set_title(f"held yaw {yaw:g} deg, fixed part moved {rec:g} mm", fontsize=9)
        ax.set_xlabel("held part's start moved, mm")
        ax.set_ylim(-0.03, 1.03)
    axes[0, 0].set_ylabel("seated (feasible trials)")
    legend_below(fig, [handles[r] for r in regs if r in handles], ncol=len(handles))
    return save_figure(fig, path)


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    if len(argv) != 1 or not Path(argv[0]).is_dir():
        print(
            "usage: python -m lfd.studies.generalisation DIR  (DIR: a multirun of +experiment=generalisation)",
            file=sys.stderr,
        )
        return 2
    root = Path(argv[0])
    try:
        table = rows(root)
    except LfdError as e:
        print(f"lfd.studies.generalisation: {e}", file=sys.stderr)
        return 2
    (root / "generalisation.json").write_text(json.dumps(table, indent=1) + "\n")
    md = markdown(table)
    (root / "generalisation.md").write_text(md)
    print(figure(table, root / "generalisation.png"))
    print(md)
    return 0


if __name__ == "__main__":
    sys.exit(main())
