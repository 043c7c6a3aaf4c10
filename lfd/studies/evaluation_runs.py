"""Running the jobs of an ``lfd-eval`` table, each through the Python API (``lfd.compose``, ``lfd.run``).

Stages are reused: the upstream stages (demos .. placement) run once per distinct upstream config
and demonstration set, and each robot's folder starts as a copy of them (``cp -r R R_a``, hard links),
so the rows of one robot rerun only what they change (calibration, replay).
"""

from __future__ import annotations

import contextlib
import json
import os
import shutil
import time
from concurrent.futures import ProcessPoolExecutor
from multiprocessing import get_context
from pathlib import Path

import lfd
from lfd.analysis import evaluation_table as et
from lfd.errors import LfdError
from lfd.pipeline import stage_hashes
from lfd.safe_io import atomic_write as _atomic_write
from lfd.stages import SPECS
from lfd.studies.evaluation_plan import Job
from lfd.studies.haptic_floor import floor_means

UPSTREAM = ["demos", "filter", "regressor", "placement"]
STAGES = [*UPSTREAM, "calibration", "replay"]


def upstream_key(job: Job) -> str:
    """The hash of the placement result this job needs (it covers demos .. placement and the seed)."""
    return stage_hashes(lfd.compose(job.overrides), SPECS)["placement"]


def _quiet_run(cfg, run_dir: Path) -> dict:
    run_dir.mkdir(parents=True, exist_ok=True)
    with open(run_dir / "lfd-eval.log", "a") as log, contextlib.redirect_stdout(log):
        return lfd.run(cfg, run_dir)


def run_upstream(overrides: tuple[str, ...], base: Path) -> None:
    """The upstream stages of one demonstration set and upstream config, into ``base``."""
    _quiet_run(lfd.compose([*overrides, f"stages=[{','.join(UPSTREAM)}]"]), base)


def _link_copy(src: Path, dst: Path) -> None:
    """``cp -r`` by hard links (the store replaces files, never writes into them), copying where links fail."""

    def link(s, d):
        try:
            os.link(s, d)
        except OSError:
            shutil.copy2(s, d)

    shutil.copytree(src, dst, copy_function=link, dirs_exist_ok=True)


def run_cell(jobs: list[Job], base: Path, cell: Path, records: Path) -> list[str]:
    """One robot's jobs of one upstream, in order, in one run folder; each job's trials to records/."""
    if not (cell / "artefacts").is_dir():
        _link_copy(base / "artefacts", cell / "artefacts")
    floor = None
    for job in jobs:
        summary = _quiet_run(lfd.compose([*job.overrides, f"stages=[{','.join(STAGES)}]"]), cell)
        rec = {
            "job": job.id,
            "overrides": list(job.overrides),
            "run_dir": str(cell),
            "replay_config_hash": summary["stages"]["replay"]["config_hash"],
            "trials": trial_records(cell, summary),
            "demo_floor": (floor := floor or demo_floor(cell)),
        }
        _atomic_write(records / f"{job.id}.json", json.dumps(rec, indent=1).encode())
    return [j.id for j in jobs]


def demo_floor(run_dir: Path) -> dict | None:
    """The demonstrations' own DTW mismatch (``lfd.studies.haptic_floor``), None where it cannot be had (fewer
    than 2 demonstrations with a wrench; the run's folder gone): the table's floor columns are then empty."""
    try:
        return floor_means(str(run_dir)) if (run_dir / "artefacts").is_dir() else None
    except (LfdError, ValueError):
        return None


def trial_records(run_dir: Path, summary: dict) -> list[dict]:
    """The per-trial outcomes of the run's current replay (``lfd.analysis.evaluation_table.trial_records``)."""
    try:
        return et.trial_records(lfd.load_run(run_dir).artefacts["replay"]["replay"], summary["replay"]["trials"])
    except ValueError as e:
        raise LfdError(f"{run_dir}: {e}") from None


def _call(fn, *args):
    """A task's result or its one-line error (a worker's exception stays a line in the report)."""
    try:
        return fn(*args), None
    except Exception as e:  # noqa: BLE001 - every job's failure is reported, then the command fails
        return None, f"{type(e).__name__}: {e}".splitlines()[0]


def progress_line(label: str, i: int, n: int, elapsed: float, err: str | None = None) -> str:
    """``[lfd-eval] robot 4/22 (940 s, ~4230 s left)``: the time left at the mean pace so far."""
    left = f", ~{elapsed / i * (n - i):.0f} s left" if 0 < i < n else ""
    return f"[lfd-eval] {label} {i}/{n} ({elapsed:.0f} s{left}){' failed: ' + err if err else ''}"


def _map(fn, tasks: list[tuple], jobs: int, label: str) -> None:
    """Run ``fn(*task)`` for every task (in ``jobs`` spawned processes when > 1), one line as each ends."""
    errors, t0 = [], time.perf_counter()
    with contextlib.ExitStack() as stack:
        if jobs <= 1:
            results = (_call(fn, *t) for t in tasks)
        else:
            pool = stack.enter_context(ProcessPoolExecutor(max_workers=jobs, mp_context=get_context("spawn")))
            results = (f.result() for f in [pool.submit(_call, fn, *t) for t in tasks])
        for i, (_, err) in enumerate(results, 1):
            errors += [err] if err else []
            print(progress_line(label, i, len(tasks), time.perf_counter() - t0, err), flush=True)
    if errors:
        raise LfdError(
            f"{len(errors)} of {len(tasks)} {label} tasks failed (first: {errors[0]}); fix it and rerun with --resume"
        )


def run_jobs(all_jobs: list[Job], out: Path, jobs: int) -> None:
    """Run the jobs without a record in out/records/ (the others are done)."""
    records = out / "records"
    records.mkdir(parents=True, exist_ok=True)
    todo = [j for j in all_jobs if not (records / f"{j.id}.json").is_file()]
    if not todo:
        return
    # the upstream does not depend on the robot: one hash per row and demonstration set (if a robot's did
    # differ, lfd.run would recompute it in that robot's folder: slower, never wrong)
    by_fit: dict[tuple[str, int], str] = {}
    keys = {}
    for j in todo:
        if (j.row, j.demo_seed) not in by_fit:
            by_fit[(j.row, j.demo_seed)] = upstream_key(j)
        keys[j] = by_fit[(j.row, j.demo_seed)]
    bases = {}
    for j in todo:
        bases.setdefault(keys[j], j)
    _map(run_upstream, [(j.overrides, out / "runs" / k / "upstream") for k, j in bases.items()], jobs, "upstream")
    cells: dict[tuple[str, int], list[Job]] = {}
    for j in todo:
        cells.setdefault((keys[j], j.robot_seed), []).append(j)
    _map(
        run_cell,
        [(js, out / "runs" / k / "upstream", out / "runs" / k / f"robot-{r}", records) for (k, r), js in cells.items()],
        jobs,
        "robot",
    )
