"""The stage contract: what a stage function receives (``Context``), returns (``StageResult``) and
declares about itself (``StageSpec``).

A stage is ``func(ctx, inputs) -> StageResult``: ``inputs`` maps each stage named in ``needs`` to
its artefacts, and each stage named in ``uses`` that finished in this run (or was reused by it) to
its artefacts too. The runner (``lfd.pipeline``) hashes the config sections in ``reads`` with the
hashes of ``needs`` and ``uses``, so a stage reruns exactly when something it depends on changed.
A stage reads its upstream artefacts from ``inputs`` only, never from the store by name.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from pydantic import BaseModel
from tqdm.auto import tqdm

from lfd.artefacts import ArtefactStore
from lfd.safe_io import ensure_folders, inside


@dataclass
class StageResult:
    """What a stage returns: its artefacts (saved in the store), its summary section and its figures."""

    artefacts: dict[str, Any]
    summary: dict = field(default_factory=dict)
    figures: list[str] = field(default_factory=list)


@dataclass(frozen=True)
class StageSpec:
    """What a stage declares about itself: its name, the config sections and upstream artefacts it reads,
    its function."""

    name: str
    reads: tuple[str, ...]  # config sections that change this stage's result
    needs: tuple[str, ...]  # upstream stages whose artefacts it consumes (each must have finished)
    func: Callable[[Context, dict], StageResult]
    cache: bool = True  # False: always rerun (cheap stages that read everything, like analysis)
    uses: tuple[str, ...] = ()  # upstream stages whose artefacts it reads when they ran (none required)


class Context:
    """What a stage sees: the validated config, the run directory, seeded randomness, progress."""

    def __init__(self, cfg: BaseModel, run_dir: Path, store: ArtefactStore, summary: dict | None = None):
        self.cfg = cfg
        self.run_dir = Path(run_dir)
        self.store = store
        self.cache_dir = Path(cfg.cache_dir).expanduser()
        self.summary = summary if summary is not None else {}  # sections of finished stages
        self.stage: str | None = None  # the stage running now, and its config hash
        self.stage_hash: str | None = None
        self.figures: list[str] = []  # published figures (run_dir/figures/...), for the report

    def rng(self, stage: str) -> np.random.Generator:
        """A generator seeded from the config seed and the stage name (independent streams)."""
        key = int.from_bytes(stage.encode(), "little") % (2**63)
        return np.random.default_rng([int(self.cfg.seed), key])

    def progress(self, iterable: Iterable, desc: str, total: int | None = None):
        """``iterable`` with a progress bar (on a terminal only, when the config's ``progress`` is on)."""
        # disable=None: bars only on a terminal, so logs and captured output stay clean
        return tqdm(
            iterable,
            desc=desc,
            total=total,
            leave=False,
            disable=None if self.cfg.progress else True,
            dynamic_ncols=True,
        )

    def result_dir(self, stage: str) -> Path | None:
        """The folder of this run's result of an earlier ``stage`` (stage.json, figures/), None if it did not run."""
        h = self.summary.get("stages", {}).get(stage, {}).get("config_hash")
        return self.store.stage_dir(stage, h) if h else None

    def figure_path(self, name: str) -> Path:
        """Where the running stage saves figure ``name``: inside its own result folder, so a run
        that fails later never overwrites an earlier run's figures; published to
        ``run_dir/figures/`` when the run's stages have finished."""
        base = self.store.stage_dir(self.stage, self.stage_hash) if self.stage else self.run_dir
        p = inside(base, f"figures/{name}", "figure")
        ensure_folders(base, p)  # no planted symlink among the folders the figure goes into
        return p
