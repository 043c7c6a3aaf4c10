"""Calibration methods over many simulated robots, from a finished run's placement.

    python -m lfd.analysis.robots_study RUN_DIR [N_ROBOTS=10] [N_TRIALS=12] [SIGMA_DEG=0.5]

Robot draws ``robot_error.seed = 0 .. N_ROBOTS-1`` with joint offsets of SIGMA_DEG are each
calibrated by every method and replay the same N_TRIALS displaced trials
(:func:`lfd.stages.replay.robots_study`). Prints one line per robot while it runs, then one JSON
object: successes per robot and method, their totals and the trials per method.
"""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from lfd import registry
from lfd.errors import LfdError
from lfd.stages.replay import robots_study


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m lfd.analysis.robots_study", description=__doc__.splitlines()[0])
    ap.add_argument("run_dir", type=Path, help="a run folder with finished placement and calibration stages")
    ap.add_argument("n_robots", type=int, nargs="?", default=10, help="robot draws (seeds 0 .. n-1)")
    ap.add_argument("n_trials", type=int, nargs="?", default=12, help="displaced trials per robot and method")
    ap.add_argument("sigma_deg", type=float, nargs="?", default=0.5, help="joint offset sigma of each draw, deg")
    a = ap.parse_args(argv)
    if not a.run_dir.is_dir():
        print(f"robots_study: {a.run_dir}: not a folder", file=sys.stderr)
        return 2
    if a.n_robots < 1 or a.n_trials < 1:
        print(f"robots_study: n_robots={a.n_robots}, n_trials={a.n_trials}; expected at least 1 each", file=sys.stderr)
        return 2
    registry.discover([])
    try:
        res = robots_study(a.run_dir, range(a.n_robots), a.n_trials, a.sigma_deg)
    except (LfdError, FileNotFoundError) as e:
        print(f"robots_study: {e}", file=sys.stderr)
        return 2
    total = {m: sum(r[m] for r in res.values()) for m in next(iter(res.values()))}
    print(json.dumps({"per_robot": res, "total": total, "trials_per_method": a.n_robots * a.n_trials}))
    return 0


if __name__ == "__main__":
    sys.exit(main())
