"""``lfd-eval``: a pre-registered evaluation table on development or held-out evaluation draws.

The table, its splits' seeds and its jobs: ``lfd.studies.evaluation_plan``; running the jobs:
``lfd.studies.evaluation_runs``; here the command: the --out folder it claims, the trials it collects
and the table's files.

    lfd-eval                                   # conf/evaluation/default.yaml, development draws
    lfd-eval --split evaluation --jobs 8       # the held-out draws (an explicit flag)
    lfd-eval --size smoke --robots 2 --out /tmp/e   # a miniature, for tests
"""

from __future__ import annotations

import argparse
import hashlib
import json
import sys
from pathlib import Path

from lfd.analysis import evaluation_files as ef
from lfd.errors import ConfigError, InputError, LfdError
from lfd.safe_io import atomic_write as _atomic_write
from lfd.studies.evaluation_plan import SIZES, SPLITS, Job, Table, check_split, load_table, plan_jobs
from lfd.studies.evaluation_runs import demo_floor, run_jobs

MARK = ".lfd-eval.json"


def claim_out(out: Path, key: dict, resume: bool) -> None:
    """Write only into a new or empty --out, or (with --resume) one this protocol wrote for the same table."""
    mark = out / MARK
    if out.exists() and not out.is_dir():
        raise ConfigError(f"config error: --out {out}: is a file, expected a folder")
    if out.is_dir() and any(out.iterdir()):
        if not mark.is_file():
            raise ConfigError(f"config error: --out {out}: an existing folder lfd-eval did not write; choose a new one")
        old = json.loads(mark.read_text())
        if not resume:
            raise ConfigError(
                f"config error: --out {out}: holds an lfd-eval table; pass --resume to finish it or choose a new --out"
            )
        if old.get("key") != key:
            was = old.get("key", {})
            raise ConfigError(
                f"config error: --out {out}: holds another table, split or size ({was.get('table')}, "
                f"{was.get('split')}, {was.get('size')}); choose a new --out"
            )
    out.mkdir(parents=True, exist_ok=True)
    _atomic_write(mark, json.dumps({"lfd": "evaluation", "key": key}, indent=1).encode())


def _fit(rec: dict) -> str:
    """The upstream (demonstrations .. placement) a record's job ran on: its run folder's parent, runs/<hash>."""
    return Path(rec.get("run_dir") or "").parent.name


def collect(all_jobs: list[Job], out: Path, split: str) -> list[dict]:
    paths = {j.id: out / "records" / f"{j.id}.json" for j in all_jobs}
    records = {i: json.loads(p.read_text()) for i, p in paths.items()}
    floors = {_fit(r): r["demo_floor"] for r in records.values() if r.get("demo_floor")}
    trials, s = [], SPLITS[split]
    for j in all_jobs:
        rec = records[j.id]
        if "demo_floor" not in rec:  # a record of an lfd-eval before the floor: from a record of the same fit,
            fit = _fit(rec)  # else from the fit's folder or the job's own, if still there
            if fit and fit not in floors:
                floors[fit] = demo_floor(out / "runs" / fit / "upstream") or demo_floor(Path(rec["run_dir"]))
            if floors.get(fit):  # kept in the record: a table resumed where the run folders are gone has it
                rec["demo_floor"] = floors[fit]
                _atomic_write(paths[j.id], json.dumps(rec, indent=1).encode())
        floor = rec.get("demo_floor") or {}
        for t in rec["trials"]:
            trials.append(
                {
                    "row": j.row,
                    "split": split,
                    "demo_seed": j.demo_seed,
                    "robot_seed": j.robot_seed,
                    "displacement_seed": s.displacement_offset + j.robot_seed,
                    **t,
                    "floor_force_N": floor.get("force_N"),
                    "floor_torque_Nm": floor.get("torque_Nm"),
                }
            )
    return trials


def write_outputs(out: Path, table: Table, path: Path, trials: list[dict], key: dict, command: str) -> None:
    """The table's five files, with the protocol that made them."""
    s = SPLITS[key["split"]]
    robots = sorted({t["robot_seed"] for t in trials})
    protocol = {
        **key,
        "table_file": str(path),
        "command": command,
        "description": table.description.strip(),
        "robot_seeds": robots,
        "demo_seeds": sorted({t["demo_seed"] for t in trials}),
        "displacement_seeds": [s.displacement_offset + r for r in robots],
        "seed_ranges": {
            "robot_error.seed": list(s.robots),
            "demos.seed": list(s.demos),
            "replay.displacement.seed": f"{s.displacement_offset} + robot seed",
            "seed": "= demos.seed",
        },
    }
    ef.write(out, trials, {r.name: r.overrides for r in table.rows}, list(table.comparisons), protocol)


def parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="lfd-eval", description="Run a pre-registered evaluation table (docs/evaluation.md)."
    )
    p.add_argument("--table", default="default", help="conf/evaluation/<name>.yaml or a path (default: default)")
    p.add_argument("--split", choices=sorted(SPLITS), default=None, help="development (default) or evaluation")
    p.add_argument(
        "--size",
        choices=sorted(SIZES),
        default="full",
        help="smoke: +experiment=smoke on every job (2 trials, 1 demonstration set unless given; development only)",
    )
    p.add_argument("--robots", type=int, help="development only: robots per row (default: the table's)")
    p.add_argument("--demo-sets", type=int, help="development only: demonstration sets (default: the table's)")
    p.add_argument("--trials", type=int, help="development only: trials per robot (default: the table's)")
    p.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="an override for every job (e.g. cache_dir=...; on the evaluation split only cache_dir and "
        "plugin_dirs); recorded in the output",
    )
    p.add_argument("--jobs", type=int, default=1, help="parallel processes (default 1)")
    p.add_argument("--resume", action="store_true", help="continue an --out: finished jobs are skipped")
    p.add_argument("--out", default=None, help="output folder (default: outputs/evaluation/<table>-<split>)")
    p.add_argument(
        "--interim",
        action="store_true",
        help="run nothing: write the table of the jobs finished so far "
        "in --out into <out>/interim/ (its header says how many of the jobs it holds)",
    )
    return p


def main(argv: list[str] | None = None) -> None:
    argv = sys.argv[1:] if argv is None else argv
    a = parser().parse_args(argv)
    try:
        table, path = load_table(a.table)
        split = a.split or "development"
        smoke = a.size == "smoke"
        robots = a.robots or (min(2, table.robots) if smoke else table.robots)
        demo_sets = a.demo_sets or (1 if smoke else table.demo_sets)
        trials = a.trials or (2 if smoke else table.trials)
        check_split(table, split, robots, demo_sets, trials, a.size, a.split is not None, a.set)
        if a.jobs < 1 or min(robots, demo_sets, trials) < 1:
            raise ConfigError("config error: --jobs, --robots, --demo-sets and --trials must be >= 1")
        out = Path(a.out or f"outputs/evaluation/{Path(a.table).stem}-{split}").expanduser()
        digest = hashlib.sha256(json.dumps(table.model_dump(), sort_keys=True).encode()).hexdigest()[:16]
        key = {
            "table": Path(a.table).stem,
            "table_sha256": digest,
            "split": split,
            "size": a.size,
            "robots": robots,
            "demo_sets": demo_sets,
            "trials": trials,
            "set": list(a.set),
        }
        all_jobs = plan_jobs(table, split, a.size, robots, demo_sets, trials, list(a.set), a.jobs)
        claim_out(out, key, a.resume or a.interim)
        command = "lfd-eval " + " ".join(argv)
        if a.interim:  # a long table's state so far: only whole jobs, the same statistics
            done = [j for j in all_jobs if (out / "records" / f"{j.id}.json").is_file()]
            if not done:
                raise InputError(f"{out}: no finished job to report (--interim)")
            (out / "interim").mkdir(exist_ok=True)
            write_outputs(
                out / "interim",
                table,
                path,
                collect(done, out, split),
                {**key, "interim": f"{len(done)} of {len(all_jobs)} jobs finished"},
                command,
            )
            print(f"[lfd-eval] wrote the interim table of {len(done)} of {len(all_jobs)} jobs: {out / 'interim'}")
            return
        print(
            f"[lfd-eval] table {key['table']}, {split} split: {len(table.rows)} rows, {len(all_jobs)} jobs -> {out}",
            flush=True,
        )
        run_jobs(all_jobs, out, a.jobs)
        write_outputs(out, table, path, collect(all_jobs, out, split), key, command)
        print(f"[lfd-eval] wrote {out / 'evaluation.md'}, evaluation.csv, evaluation.json, comparisons.csv, trials.csv")
    except LfdError as e:
        print(f"lfd-eval: {e}", file=sys.stderr)
        sys.exit(e.exit_code)


if __name__ == "__main__":
    main()
