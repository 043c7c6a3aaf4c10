"""``python -m lfd.studies.adaptation_plots RUN_A RUN_B [--trial I] [--out FILE]``: the sensed wrench of
the same trial (same seeds: same robot, same box displacement) in two finished runs, say
``adaptation=none`` and a policy, over the demonstrations' mean +- 2 sigma, with the policy's events as
vertical lines (the first trial whose outcome differs, by default; drawn by
``lfd.analysis.adaptation_plots.plot_wrench_pair``).
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

from lfd.analysis.adaptation_plots import plot_wrench_pair
from lfd.artefacts import ArtefactStore
from lfd.errors import InputError, LfdError
from lfd.summary_keys import upgrade


def _load_run(run: Path):
    run = Path(run)
    try:
        store = ArtefactStore(run)
        rep = store.load("replay")["replay"]
    except LfdError:  # the store's own line names the stage
        raise InputError(f"{run}: no finished replay stage here; expected an lfd run folder") from None
    except (FileNotFoundError, OSError, KeyError) as e:
        raise InputError(f"{run}: no finished replay stage here ({e}); expected an lfd run folder") from None
    try:
        ref = store.load("regressor")["reference"]
    except (FileNotFoundError, OSError, KeyError):
        ref = None
    try:
        s = upgrade(json.loads((run / "summary.json").read_text()))
    except (OSError, ValueError):
        s = {}
    return rep, ref, s


def _label(summary: dict, run: Path) -> str:
    a = (summary.get("replay") or {}).get("adaptation") or {}
    return f"adaptation={a.get('policy', '?')}" if a else str(run)


def wrench_pair_from_runs(run_a, run_b, path, trial: int | None = None) -> str:
    """The wrench of one trial in run A and in run B (two finished run folders that ran the same trials);
    ``trial`` None: the first whose outcome differs between the runs, else trial 0."""
    rep_a, ref, s_a = _load_run(run_a)
    rep_b, _, s_b = _load_run(run_b)
    n = min(len(rep_a.success), len(rep_b.success))
    if trial is None:
        differ = np.flatnonzero(np.asarray(rep_a.success[:n]) != np.asarray(rep_b.success[:n]))
        trial = int(differ[0]) if differ.size else 0
    if not 0 <= trial < n:
        raise InputError(f"--trial {trial}: the runs have {n} trials in common (0 to {n - 1})")
    if not np.allclose(rep_a.displacement[trial], rep_b.displacement[trial], atol=1e-12):
        raise InputError(
            f"{run_a} and {run_b}: trial {trial} started the box at different displacements; "
            "expected two runs of the same trials (same seed and robot_error.seed)"
        )
    ok = lambda rep: "seated" if rep.success[trial] else "not seated"  # noqa: E731
    events = (((s_a.get("replay") or {}).get("trials") or [{}] * (trial + 1))[trial].get("adaptation") or {}).get(
        "events"
    )
    la, lb = _label(s_a, Path(run_a)), _label(s_b, Path(run_b))
    d = rep_a.displacement[trial]
    return plot_wrench_pair(
        path,
        rep_a.t,
        rep_a.wrench[trial],
        rep_b.t,
        rep_b.wrench[trial],
        f"A {la} ({ok(rep_a)})",
        f"B {lb} ({ok(rep_b)})",
        None if ref is None else ref.t,
        None if ref is None else ref.wrench_mean,
        None if ref is None else ref.wrench_cov,
        events,
        title=f"Wrench on {{R}}, trial {trial} (box off by dx {d[0] * 1e3:+.1f} mm, dy {d[1] * 1e3:+.1f} mm, "
        f"dyaw {np.rad2deg(d[2]):+.1f} deg): {la} vs {lb}",
    )


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m lfd.studies.adaptation_plots", description=__doc__.splitlines()[0])
    ap.add_argument("run_a", type=Path, help="a run folder (say the one with the policy)")
    ap.add_argument("run_b", type=Path, help="a run folder of the same trials (say adaptation=none)")
    ap.add_argument("--trial", type=int, default=None, help="trial index (default: the first whose outcome differs)")
    ap.add_argument("--out", type=Path, default=None, help="PNG path (default: RUN_A/figures/wrench_pair.png)")
    a = ap.parse_args(argv)
    try:
        print(wrench_pair_from_runs(a.run_a, a.run_b, a.out or a.run_a / "figures" / "wrench_pair.png", a.trial))
    except LfdError as e:
        print(f"adaptation_plots: {e}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
