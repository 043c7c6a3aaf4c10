"""Many replay trials in parallel: one process per core, each with its own compiled model.

A worker is set up once (:func:`init_worker`: model, controller, references) and then runs trials;
``workers=1`` runs them in this process.
"""

from __future__ import annotations

import multiprocessing as mp
import os

import numpy as np

from lfd import plugin_checks, registry
from lfd.errors import LfdError
from lfd.sim.adapter import adapter_factory
from lfd.sim.contacts import geom_classes
from lfd.sim.gripper_command import gripper_schedule
from lfd.sim.native import run_trials_native
from lfd.sim.plan import ReplayPlan, TrialResult
from lfd.sim.robot import RobotIndex
from lfd.sim.trial import run_trial
from lfd.sim.trial_setup import build_model, control_reference, own_model

_WORKER: dict = {}  # this process's worker state (set by init_worker)


def init_worker(plan: ReplayPlan) -> None:
    import mujoco

    registry.discover(plan.plugin_dirs)  # a spawned worker sees only what it imports

    m = build_model(plan)
    ctrl = registry.build("controller", plan.controller)
    idx = RobotIndex.of(m, plan.task)
    t_ctrl, ref = control_reference(plan, ctrl.needs_tool, needs_demo=getattr(ctrl, "needs_demo", False))
    travel = float(m.jnt_range[m.actuator_trnid[idx.gripper_act, 0], 1])
    grip, held = gripper_schedule(plan, t_ctrl, idx.open_width, travel)
    _WORKER.update(
        plan=plan,
        m=m,
        d=mujoco.MjData(m),
        ctrl=ctrl,
        idx=idx,
        t_ctrl=t_ctrl,
        ref=ref,
        grip=grip,
        held=held,
        own=own_model(plan),
        physics0=(m.geom_friction.copy(), m.geom_solref.copy()),
        classes=geom_classes(m, idx.gripper_geoms),
        adapt=adapter_factory(plan),
    )


def _run_one(args) -> TrialResult:
    i, disp = args
    try:
        return run_trial(i, np.asarray(disp, float), **_WORKER)
    except LfdError:
        raise
    except Exception as e:
        # from a worker process the parent gets the error without its traceback: name a plugin here
        line = plugin_checks.attribute(e, "replay", registry.plugin_entries())
        if line is None:
            raise
        raise line from None


def run_trials(
    plan: ReplayPlan, displacements: np.ndarray, workers: int | None = None, progress=None, on_chunk=None
) -> list[TrialResult]:
    """Run every trial, in parallel across processes (``replay.workers``; 1 = in this process), or with
    ``replay.engine=native`` on as many threads of this process (``lfd.sim.native``; ``on_chunk``: its
    chunk hook)."""
    n = len(displacements)
    w = plan.replay.workers if workers is None else workers
    outer = mp.get_start_method(allow_none=True)
    foreign = outer not in (None, "fork", "spawn", "forkserver")  # inside a joblib/loky worker
    if not w:  # 0 = all cores, but a launcher job (Hydra joblib) already shares them with its siblings
        w = 1 if foreign else (os.cpu_count() or 1)
    w = min(n, w)
    if plan.replay.engine == "native":
        return run_trials_native(plan, displacements, w, progress=progress, on_chunk=on_chunk)
    if on_chunk is not None:
        raise LfdError(
            "run_trials: a chunk hook needs replay.engine=native (the python engine steps one control period at a time)"
        )
    jobs = [(i, displacements[i]) for i in range(n)]
    wrap = progress or (lambda it, **kw: it)
    if w <= 1:
        init_worker(plan)
        return [_run_one(j) for j in wrap(jobs, total=n)]
    ctx = mp.get_context("spawn")  # no fork after torch/OpenMP threads
    # a spawned child re-applies the parent's *global* start method; inside a joblib/loky worker
    # (Hydra's joblib launcher) that is 'loky', which a fresh interpreter does not know
    if foreign:
        mp.set_start_method("spawn", force=True)
    try:
        with ctx.Pool(w, initializer=init_worker, initargs=(plan,)) as pool:
            out = list(wrap(pool.imap(_run_one, jobs), total=n))
    finally:
        if foreign:
            mp.set_start_method(outer, force=True)
    return sorted(out, key=lambda r: r.index)
