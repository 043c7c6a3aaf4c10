"""Shared fixtures: a short synthetic dataset generated once per session (2 trials of 10 s)."""

from __future__ import annotations

from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest


def _discover():
    """Register the built-ins (idempotent). Runs at collection, before the root conftest snapshots the
    registry for each test: registrations made inside a test are rolled back after it."""
    from lfd.composition import discover

    discover(["plugins"])


_discover()

SHORT = {"name": "synthetic", "n_trials": 2, "duration": 10.0, "render": False, "plot": False}


def make_ctx(tmp: Path, demos: dict | None = None, seed: int = 0, markers=None, task=None):
    """A pipeline Context over a minimal config (task, markers, seed, cache) for the demos stage."""
    from lfd.stage import Context
    from lfd.world.ft_sensor import FTSensorConfig
    from lfd.world.markers import MarkersConfig
    from lfd.world.task import TaskConfig

    cfg = SimpleNamespace(
        task=task or TaskConfig(),
        markers=markers or MarkersConfig(),
        ft_sensor=FTSensorConfig(),
        seed=seed,
        cache_dir=str(tmp / "cache"),
        progress=False,
        demos=demos or SHORT,
    )
    return Context(cfg, tmp / "run", None)


def run_demos(ctx, demos: dict):
    from lfd import registry

    _discover()
    return registry.build("demos", demos)(ctx)


@pytest.fixture(scope="session")
def short_run(tmp_path_factory):
    """(ctx, StageResult) of the short dataset, generated into a session cache."""
    tmp = tmp_path_factory.mktemp("synth_short")
    ctx = make_ctx(tmp)
    return ctx, run_demos(ctx, SHORT)


@pytest.fixture(scope="session")
def world_and_trial():
    """A SynthWorld (10 s trials) and one simulated trial with its lab recording."""
    from lfd.synth.params import SyntheticParams
    from lfd.synth.record import record
    from lfd.synth.simulate import SynthWorld
    from lfd.world.markers import resolve_layout
    from lfd.world.task import TaskConfig

    task = TaskConfig()
    layout = resolve_layout(None)
    params = SyntheticParams(duration=10.0, swap_label=True, dropout_frac=0.03)
    world = SynthWorld(task, layout, params)
    rng = np.random.default_rng([7, 0])
    sim = world.simulate(rng)
    rec = record(sim, layout, params, world.T_W_R, task.gripper.open_width, rng, "trial_00")
    return world, sim, rec, params
