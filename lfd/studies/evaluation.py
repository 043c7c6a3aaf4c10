"""``lfd-eval``: a pre-registered evaluation table on development or held-out evaluation draws.

A table (``conf/evaluation/<name>.yaml``) names its rows (configurations as overrides), the paired
comparisons, the robots and demonstration sets. Every job is one row x one demonstration set x one
simulated robot, run through the Python API (``lfd.compose``, ``lfd.run``); the protocol alone sets the
seeds (``SPLITS``: robots, displacements, demonstrations; docs/evaluation.md), so no row can choose its
draws. Stages are reused: the upstream stages (demos .. placement) run once per distinct upstream config
and demonstration set, and each robot's folder starts as a copy of them (``cp -r R R_a``, hard links),
so the rows of one robot rerun only what they change (calibration, replay).

    lfd-eval                                   # conf/evaluation/default.yaml, development draws
    lfd-eval --split evaluation --jobs 8       # the held-out draws (an explicit flag)
    lfd-eval --size smoke --robots 2 --out /tmp/e   # a miniature, for tests
"""

from __future__ import annotations

import argparse
import contextlib
import hashlib
import json
import os
import re
import shutil
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass
from multiprocessing import get_context
from pathlib import Path
from typing import Literal

import yaml
from pydantic import BaseModel, ConfigDict, Field, ValidationError, field_validator, model_validator

import lfd
from lfd.analysis import evaluation_table as et
from lfd.composition import CONF_DIR
from lfd.errors import ConfigError, InputError, LfdError
from lfd.pipeline import stage_hashes
from lfd.safe_io import atomic_write as _atomic_write
from lfd.stages import SPECS

MARK = ".lfd-eval.json"
UPSTREAM = ["demos", "filter", "regressor", "placement"]
STAGES = [*UPSTREAM, "calibration", "replay"]
EVAL_MIN_ROBOTS, EVAL_MIN_DEMO_SETS, EVAL_MIN_TRIALS = 10, 3, 30
EVAL_SET_KEYS = ("cache_dir", "plugin_dirs")  # where things are kept, not what runs


@dataclass(frozen=True)
class Split:
    """Where a split's draws come from: robot_error.seed and demos.seed ranges (inclusive), and the
    offset of each robot's displacement seed (replay.displacement.seed = offset + robot seed)."""

    robots: tuple[int, int]
    demos: tuple[int, int]
    displacement_offset: int


SPLITS = {
    "development": Split(robots=(0, 99), demos=(0, 99), displacement_offset=0),
    "evaluation": Split(robots=(1000, 1999), demos=(1000, 1999), displacement_offset=10000),
}
# the protocol's keys: a row or --set that wrote them would choose its own draws
OWNED = (
    "seed",
    "robot_error.seed",
    "demos.seed",
    "replay.displacement.seed",
    "replay.n_trials",
    "stages",
    "run_dir",
    "resume",
)
SIZES = {"full": [], "smoke": ["+experiment=smoke"]}


class Row(BaseModel):
    model_config = ConfigDict(extra="forbid")
    name: str = Field(pattern=r"^[A-Za-z0-9_.-]+$", description="the row's label (file names, tables)")
    overrides: list[str] = Field([], description="Hydra overrides of this configuration, after the table's")
    demo_sets: int | None = Field(
        None,
        ge=1,
        le=100,
        description="demonstration sets (null: the table's); 1 only "
        "for a row that does not depend on the fit, said explicitly",
    )
    description: str = ""


class Table(BaseModel):
    """A pre-registered table (conf/evaluation/<name>.yaml)."""

    model_config = ConfigDict(extra="forbid")
    description: str = ""
    split: Literal["development", "evaluation"] = Field(
        "development", description="the split the table is registered for (evaluation also needs --split evaluation)"
    )
    robots: int = Field(10, ge=1, le=1000, description="simulated robots (robot_error.seed) per row")
    demo_sets: int = Field(3, ge=1, le=100, description="demonstration sets (demos.seed) per row")
    trials: int = Field(30, ge=1, le=10000, description="trials per robot: its own displacements (replay.n_trials)")
    overrides: list[str] = Field([], description="overrides of every job, before the row's")
    rows: list[Row] = Field(min_length=1)
    comparisons: list[tuple[str, str]] = Field([], description="[A, B] pairs of row names, A against B")

    @field_validator("comparisons", mode="before")
    @classmethod
    def _pairs(cls, v):
        return [(c["a"], c["b"]) if isinstance(c, dict) else c for c in v or []]

    @model_validator(mode="after")
    def _names(self):
        names = [r.name for r in self.rows]
        dup = sorted({n for n in names if names.count(n) > 1})
        if dup:
            raise ValueError(f"rows: names {dup} appear more than once")
        for a, b in self.comparisons:
            for n in (a, b):
                if n not in names:
                    raise ValueError(f"comparisons: {n!r} is not a row; rows are {names}")
        for r in self.rows:
            for o in [*self.overrides, *r.overrides]:
                check_override(o, f"row {r.name}")
        return self


def check_override(o: str, where: str) -> None:
    key = re.split(r"[=]", o.lstrip("+~"), maxsplit=1)[0].strip()
    if key in OWNED:
        raise ValueError(
            f"{where}: override {o!r} sets {key}, which the protocol sets per job (see docs/evaluation.md)"
        )


def load_table(name_or_path: str) -> tuple[Table, Path]:
    """A table by name (conf/evaluation/<name>.yaml) or by path to a YAML file."""
    p = Path(name_or_path)
    if p.suffix not in (".yaml", ".yml"):
        p = CONF_DIR / "evaluation" / f"{name_or_path}.yaml"
    if not p.is_file():
        shipped = sorted(f.stem for f in (CONF_DIR / "evaluation").glob("*.yaml"))
        raise ConfigError(f"config error: table {name_or_path}: no file {p}; tables are {shipped} or a path to a .yaml")
    try:
        raw = yaml.safe_load(p.read_text()) or {}
        return Table.model_validate(raw), p
    except yaml.YAMLError as e:
        raise ConfigError(f"config error: {p}: not YAML ({str(e).splitlines()[0]})") from None
    except ValidationError as e:
        err = e.errors()[0]
        where = ".".join(str(x) for x in err["loc"])
        msg = err["msg"].removeprefix("Value error, ")
        raise ConfigError(f"config error: {p}: {where + ': ' if where else ''}{msg}") from None


@dataclass(frozen=True)
class Job:
    row: str
    demo_seed: int
    robot_seed: int
    overrides: tuple[str, ...]

    @property
    def id(self) -> str:
        return f"{self.row}__d{self.demo_seed}__r{self.robot_seed}"


def plan_jobs(
    table: Table, split: str, size: str, robots: int, demo_sets: int, trials: int, extra: list[str], jobs: int
) -> list[Job]:
    """Every job of the table with the split's seeds (``SPLITS``)."""
    s = SPLITS[split]
    for n, (lo, hi), what in ((robots, s.robots, "robots"), (demo_sets, s.demos, "demonstration sets")):
        if n > hi - lo + 1:
            raise ConfigError(f"config error: {n} {what}: the {split} split has {hi - lo + 1} ({lo}-{hi})")
    out = []
    for row in table.rows:
        n_demo = min(row.demo_sets or demo_sets, demo_sets)
        for d in range(s.demos[0], s.demos[0] + n_demo):
            for r in range(s.robots[0], s.robots[0] + robots):
                own = [
                    f"seed={d}",
                    f"demos.seed={d}",
                    f"robot_error.seed={r}",
                    f"replay.displacement.seed={s.displacement_offset + r}",
                    f"replay.n_trials={trials}",
                    "progress=false",
                ] + (["replay.workers=1"] if jobs > 1 else [])
                out.append(Job(row.name, d, r, (*SIZES[size], *table.overrides, *row.overrides, *extra, *own)))
    return out


def check_split(
    table: Table, split: str, robots: int, demo_sets: int, trials: int, size: str, given: bool, sets: list[str] = ()
) -> None:
    """The evaluation split is run only when asked for by name, as registered (``given``: --split was passed;
    ``sets``: the --set overrides, on the evaluation split only those of ``EVAL_SET_KEYS``)."""
    for o in sets:
        try:
            check_override(o, "--set")
        except ValueError as e:
            raise ConfigError(f"config error: {e}") from None
    if table.split == "evaluation" and not given:
        raise ConfigError("config error: this table is registered for the evaluation split; pass --split evaluation")
    if split != "evaluation":
        return
    for o in sets:
        if o.lstrip("+").split("=", 1)[0] not in EVAL_SET_KEYS:
            raise ConfigError(
                f"config error: --split evaluation: --set {o} would change the registered rows; "
                f"allowed there: {', '.join(EVAL_SET_KEYS)}"
            )
    if size != "full" or robots != table.robots or demo_sets != table.demo_sets or trials != table.trials:
        raise ConfigError(
            "config error: --split evaluation runs the table as registered (no --size, --robots, "
            "--demo-sets or --trials)"
        )
    if robots < EVAL_MIN_ROBOTS or trials < EVAL_MIN_TRIALS:
        raise ConfigError(
            f"config error: evaluation: robots={robots}, trials={trials}; expected >= "
            f"{EVAL_MIN_ROBOTS} robots with >= {EVAL_MIN_TRIALS} trials each"
        )
    for row in table.rows:
        n = row.demo_sets or table.demo_sets
        if n < EVAL_MIN_DEMO_SETS and row.demo_sets != 1:
            raise ConfigError(
                f"config error: evaluation: row {row.name} has {n} demonstration sets; expected >= "
                f"{EVAL_MIN_DEMO_SETS} (or demo_sets: 1 on a row that does not depend on the fit)"
            )


# -- running -----------------------------------------------------------------------------------------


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
    for job in jobs:
        summary = _quiet_run(lfd.compose([*job.overrides, f"stages=[{','.join(STAGES)}]"]), cell)
        rec = {
            "job": job.id,
            "overrides": list(job.overrides),
            "run_dir": str(cell),
            "replay_config_hash": summary["stages"]["replay"]["config_hash"],
            "trials": trial_records(cell, summary),
        }
        _atomic_write(records / f"{job.id}.json", json.dumps(rec, indent=1).encode())
    return [j.id for j in jobs]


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
            print(
                f"[lfd-eval] {label} {i}/{len(tasks)} ({time.perf_counter() - t0:.0f} s)"
                f"{' failed: ' + err if err else ''}",
                flush=True,
            )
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


# -- the command -------------------------------------------------------------------------------------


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


def collect(all_jobs: list[Job], out: Path, split: str) -> list[dict]:
    trials = []
    for j in all_jobs:
        rec = json.loads((out / "records" / f"{j.id}.json").read_text())
        s = SPLITS[split]
        for t in rec["trials"]:
            trials.append(
                {
                    "row": j.row,
                    "split": split,
                    "demo_seed": j.demo_seed,
                    "robot_seed": j.robot_seed,
                    "displacement_seed": s.displacement_offset + j.robot_seed,
                    **t,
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
    et.write(out, trials, {r.name: r.overrides for r in table.rows}, list(table.comparisons), protocol)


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
