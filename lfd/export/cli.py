"""lfd-export RUN_DIR --format mcap|csv|lerobot --out PATH.

The run's plan for a real Kinova Gen3, or its demonstrations as a LeRobot dataset.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from lfd.errors import LfdError
from lfd.export.lerobot import write_lerobot
from lfd.export.plan import load_plan, resample
from lfd.export.writers import write_csv, write_mcap

WRITERS = {"mcap": write_mcap, "csv": write_csv}


def _floats(text: str) -> list[float]:
    try:
        return [float(x) for x in text.replace(",", " ").split()]
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r}: expected 7 numbers separated by commas (rad)") from None


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="lfd-export", description=__doc__.splitlines()[0])
    ap.add_argument("run_dir", type=Path, help="a finished lfd run (with a placement)")
    ap.add_argument(
        "--format",
        choices=sorted([*WRITERS, "lerobot"]),
        required=True,
        help="mcap: a rosbag2 folder (mcap storage); csv: one CSV file; lerobot: the filtered "
        "demonstrations as a LeRobot v3.0 dataset folder (docs/formats.md)",
    )
    ap.add_argument("--replays", action="store_true", help="lerobot: the replay trials as episodes too")
    ap.add_argument("--out", type=Path, required=True, help="the bag folder or CSV file to write (must not exist)")
    ap.add_argument("--force", action="store_true", help="replace an earlier lfd-export output at --out")
    ap.add_argument(
        "--lead-in-s",
        type=float,
        default=5.0,
        help="time to move from --start-q, at rest, to the plan's first point (s, > 0)",
    )
    ap.add_argument(
        "--start-q",
        type=_floats,
        default=None,
        metavar="Q1,...,Q7",
        help="the arm's current measured joints, rad (default: the plan's first posture)",
    )
    ap.add_argument(
        "--lead-out-s", type=float, default=2.0, help="time to bring the arm to rest after the plan (s, > 0)"
    )
    ap.add_argument(
        "--time-scale",
        type=float,
        default=1.0,
        help="slow the plan down by this factor (>= 1) where it exceeds the Gen3's joint limits",
    )
    ap.add_argument(
        "--rate",
        type=float,
        default=None,
        help="resample to this control rate, Hz (e.g. 1000 for Kortex low-level servoing); "
        "default: the placement's own samples",
    )
    a = ap.parse_args(argv)
    for flag, v, ok, want in (
        ("--lead-in-s", a.lead_in_s, a.lead_in_s > 0, "a time > 0 s (the arm starts at rest)"),
        ("--lead-out-s", a.lead_out_s, a.lead_out_s > 0, "a time > 0 s (the arm ends at rest)"),
        ("--time-scale", a.time_scale, 1 <= a.time_scale <= 100, "a factor in [1, 100]"),
    ):
        if not ok:
            print(f"lfd-export: {flag} {v}: expected {want}", file=sys.stderr)
            return 2
    if a.rate is not None and not 0 < a.rate <= 10000:
        print(f"lfd-export: --rate {a.rate}: expected a rate in (0, 10000] Hz", file=sys.stderr)
        return 2
    try:
        if a.format == "lerobot":
            out = write_lerobot(a.run_dir, a.out, a.force, a.replays)
            print(f"{out}: LeRobot dataset (v3.0)")
            return 0
        plan = load_plan(a.run_dir, a.lead_in_s, a.start_q, a.lead_out_s, a.time_scale)
        if a.rate is not None:
            plan = resample(plan, a.rate)
        out = WRITERS[a.format](plan, a.out, a.force)
    except LfdError as e:
        print(f"lfd-export: {e}", file=sys.stderr)
        return 2
    except OSError as e:
        print(f"lfd-export: {e.filename or a.out}: {e.strerror or e}", file=sys.stderr)
        return 1
    for n in plan.notes:
        print(f"lfd-export: note: {n}", file=sys.stderr)
    print(f"{out}: {len(plan.t)} points over {plan.t[-1] - plan.t[0]:.3f} s, joints {', '.join(plan.joint_names)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
