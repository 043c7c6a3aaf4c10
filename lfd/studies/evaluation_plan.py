"""The protocol of ``lfd-eval``: a pre-registered table, the splits' seeds, and the jobs they make.

A table (``conf/evaluation/<name>.yaml``) names its rows (configurations as overrides), the paired
comparisons, the robots and demonstration sets. Every job is one row x one demonstration set x one
simulated robot; the protocol alone sets the seeds (``SPLITS``: robots, displacements, demonstrations;
docs/evaluation.md), so no row can choose its draws.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path
from typing import Literal

import yaml
from pydantic import BaseModel, ConfigDict, Field, ValidationError, field_validator, model_validator

from lfd.composition import CONF_DIR
from lfd.errors import ConfigError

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
