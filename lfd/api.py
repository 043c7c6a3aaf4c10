"""The Python API, for notebooks and scripts: the same configs, runs and artefacts as the ``lfd``
command, and the pipeline's building blocks on plain arrays.

Whole runs::

    import lfd

    cfg = lfd.compose(["+experiment=smoke", "regressor=promp"])  # validated, as `lfd ...` would run it
    summary = lfd.run(cfg, "outputs/notebook")  # the stages, cached in the folder
    run = lfd.load_run("outputs/notebook")  # typed artefacts + summary
    run.artefacts["regressor"]["reference"].p  # (T, 3) in {R}, m

Building blocks (no config needed; defaults are the models' defaults)::

    model = lfd.fit_gmr(t, y, n_components=8)
    mean, cov = model.predict(t_query)
    sol = lfd.solve_pmp(reference, base=[-0.5, 0.0, 0.0])  # one base [x, y, yaw] in {R}
    ev = lfd.place(reference, bases)  # score given bases (N, 3)
    trial = lfd.replay_trial(sol.t, sol.q[0], reference.d, base)  # one MuJoCo trial

``lfd.discover(plugin_dirs)`` registers plugins; then ``lfd.compose(["filter=my_filter"])`` and
``lfd.build("filter", "my_filter", window=9)`` select them like the built-ins.
"""

from __future__ import annotations

import json
import os
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from types import SimpleNamespace
from typing import Any

import numpy as np
from pydantic import BaseModel, ValidationError

from lfd import app, composition, registry
from lfd.artefacts import ArtefactStore
from lfd.config import format_validation_error
from lfd.control.felt_release import release_room_s
from lfd.errors import ConfigError, InputError
from lfd.kinematics.costs import make_cost
from lfd.kinematics.robot import load_robot, robot_config
from lfd.pipeline import run as _run_pipeline
from lfd.placement.optimisers import CRITERIA, PlacementCriteria
from lfd.placement.problem import PlacementProblem, base_matrix
from lfd.safe_io import read_bytes
from lfd.sim.config import ReplayConfig
from lfd.sim.held_start import nominal_held_start
from lfd.sim.plan import ReplayPlan
from lfd.sim.pool import run_trials
from lfd.stages import NAMES as STAGE_NAMES
from lfd.stages import SPECS
from lfd.stages.placement import base_height, keep_out_points
from lfd.stats.gmr import FIT, GaussianMixtureRegression, MixtureFit
from lfd.summary_keys import upgrade
from lfd.types import Reference
from lfd.world.scene import T_W_R
from lfd.world.task import task_config

__all__ = [
    "discover",
    "compose",
    "run",
    "load_run",
    "RunResult",
    "build",
    "options",
    "reference",
    "fit_gmr",
    "solve_pmp",
    "place",
    "replay_trial",
]


def discover(plugin_dirs: Sequence[str | Path] = (registry.DEFAULT_PLUGIN_DIR,)) -> None:
    """Register the built-ins, installed entry points and the ``*.py`` plugins in ``plugin_dirs``
    (idempotent), so that every one is selectable by ``compose`` and ``build``."""
    composition.discover(list(plugin_dirs))


def compose(overrides: Sequence[str] = (), *, cwd: str | Path | None = None) -> BaseModel:
    """The validated config the ``lfd`` command would run for these overrides (no sweeps), with
    lfd's conf/ and the project's ``conf/`` in ``cwd`` (default: the current folder) searched.

    Plugins named by ``plugin_dirs=[...]`` (default ``plugins/``) are discovered first. A mistake
    raises ConfigError with the same one line the command prints."""
    overrides = [str(o) for o in overrides]
    composition.use_config_dirs(composition.project_config_dirs([], Path(cwd) if cwd else None))
    composition.discover(composition.plugin_dirs_of(overrides))
    return composition.compose_checked(overrides)


def run(config: BaseModel | Sequence[str], run_dir: str | Path) -> dict:
    """Run the configured stages in ``run_dir`` (finished stages with the same config are reused)
    and return the summary (also written to run_dir/summary.json). ``config`` is a composed config
    or a list of overrides."""
    if not isinstance(run_dir, (str, os.PathLike)) or not str(run_dir):
        raise InputError(f"run: run_dir={run_dir!r}; expected the path of a folder (new, empty or an lfd run)")
    if not isinstance(config, BaseModel):
        config = compose(config)
    run_dir = Path(run_dir).expanduser()
    with app.claim_run(config, run_dir):
        return _run_pipeline(config, run_dir, SPECS)


@dataclass
class RunResult:
    """A run directory read back: the summary and, per finished stage, its typed artefacts and the
    config sections it was made from."""

    run_dir: Path
    summary: dict
    artefacts: dict[str, dict[str, Any]] = field(default_factory=dict)
    configs: dict[str, dict] = field(default_factory=dict)
    figures: list[Path] = field(default_factory=list)

    @property
    def stages(self) -> list[str]:
        """The stages whose results the run directory holds, in pipeline order."""
        return list(self.artefacts)


def load_run(run_dir: str | Path) -> RunResult:
    """Read a run directory: summary.json and every stage's current result (only the artefact types
    lfd writes are decoded; nothing is unpickled)."""
    d = Path(run_dir).expanduser()
    if not (d / "summary.json").is_file() and not (d / "artefacts").is_dir():
        raise InputError(f"{d}: not an lfd run directory (no summary.json, no artefacts/)")
    try:
        summary = json.loads(read_bytes(d, "summary.json", 1 << 26)) if (d / "summary.json").is_file() else {}
    except (OSError, ValueError) as e:
        raise InputError(f"{d / 'summary.json'}: not readable JSON ({e})") from None
    if not isinstance(summary, dict):
        raise InputError(f"{d / 'summary.json'}: expected a JSON object, got {type(summary).__name__}")
    store = ArtefactStore(d)
    store.check_types()
    out = RunResult(run_dir=d, summary=upgrade(summary))  # a summary from before a key was renamed: today's keys
    for stage in STAGE_NAMES:
        h = store.current_hash(stage)
        if h is None:
            continue
        m = store.manifest(stage, h)
        if m is None:
            continue
        out.artefacts[stage] = store.load(stage, h)
        out.configs[stage] = m.get("config", {})
    out.figures = sorted((d / "figures").glob("*.png")) if (d / "figures").is_dir() else []
    return out


def build(kind: str, name: str, **params) -> Any:
    """An implementation of ``kind`` (``filter``, ``regressor``, ``cost``, ...) with validated
    parameters, e.g. ``build("regressor", "promp", n_basis=20)``."""
    if kind not in registry.KINDS:
        raise ConfigError(f"config error: {kind}: not a kind; kinds are {', '.join(registry.KINDS)}")
    registry.load_builtins()  # plugins need discover
    return registry.build(kind, {"name": name, **params})


def options(kind: str) -> list[str]:
    """The registered implementations of ``kind`` (after ``discover`` for plugins)."""
    registry.load_builtins()  # plugins need discover
    names = registry.options(kind)
    if names is None:
        raise ConfigError(f"config error: {kind}: not a kind; kinds are {', '.join(registry.KINDS)}")
    return names


def reference(t, p, R, d=None, cov=None) -> Reference:
    """A ``Reference`` in {R} from arrays: t (T,) s, p (T, 3) m, R (T, 3, 3), d (T,) m finger
    distance (default 0), cov (T, 7, 7) (default 0)."""
    t = np.asarray(t, float)
    if t.ndim != 1 or len(t) < 2 or not np.isfinite(t).all() or np.any(np.diff(t) <= 0):
        raise InputError(f"reference: t has shape {t.shape}; expected (T,) finite, increasing times in s, T >= 2")
    T = len(t)
    p, R = np.asarray(p, float), np.asarray(R, float)
    d = np.zeros(T) if d is None else np.asarray(d, float)
    cov = np.zeros((T, 7, 7)) if cov is None else np.asarray(cov, float)
    for name, arr, shape in (("p", p, (T, 3)), ("R", R, (T, 3, 3)), ("d", d, (T,)), ("cov", cov, (T, 7, 7))):
        if arr.shape != shape:
            raise InputError(f"reference: {name} has shape {arr.shape}; expected {shape} for {T} times")
        if not np.isfinite(arr).all():
            raise InputError(
                f"reference: {name} holds {arr.size - np.count_nonzero(np.isfinite(arr))} NaN or inf values; "
                f"expected finite numbers"
            )
    return Reference(t=t, p=p, R=R, d=d, cov=cov)


def fit_gmr(x, y, n_components: int = FIT.n_components, *, seed: int = 0, **fit):
    """Gaussian mixture regression of y (N, Do) on x (N,) or (N, Di): the fitted model, whose
    ``predict(x_query) -> (mean, cov)`` and ``mixture`` (weights, means, covariances) are in the
    data's units. EM runs on standardised features (see ``lfd.stats.gmr``); ``fit`` takes the other
    fields of ``MixtureFit`` (``init``, ``tol``, ``reg_covar`` ...), whose defaults are
    ``regressor=gmr``'s, so the same call fits the pipeline's model."""
    try:
        params = MixtureFit(n_components=n_components, **fit)
    except ValidationError as e:
        raise ConfigError(
            format_validation_error(e, prefix="fit_gmr", raw={"n_components": n_components, **fit}, model=MixtureFit)
        ) from None
    return GaussianMixtureRegression(**params.model_dump(), random_state=seed).fit(x, y)


def _robot_and_task(robot, task):
    registry.load_builtins()  # plugins need discover
    return (robot_config(robot), task if isinstance(task, BaseModel) else task_config(task))


def _default_z(robot_cfg, task_cfg) -> float:
    return base_height(SimpleNamespace(robot=robot_cfg, task=task_cfg))


def _solver(solver):
    """The PMP solver from a section (default: not compiled, so a notebook starts at once)."""
    return registry.build("solver", {"name": "pmp", "compile": False, **(solver or {})})


def _is_reference(ref, who: str) -> None:
    if not isinstance(ref, Reference):
        raise InputError(
            f"{who}: reference is a {type(ref).__name__}; expected an lfd.types.Reference "
            f"(lfd.reference(t, p, R, d) makes one)"
        )


def _bases(bases) -> np.ndarray:
    b = np.atleast_2d(np.asarray(bases, float))
    if b.ndim != 2 or b.shape[1] != 3 or not 1 <= len(b) <= MAX_BASES:
        raise InputError(
            f"bases: shape {np.shape(bases)}; expected (3,) or (N, 3) [x m, y m, yaw rad] in {{R}} with "
            f"1 <= N <= {MAX_BASES} (score more in batches)"
        )
    if not np.isfinite(b).all():
        raise InputError("bases: NaN or inf in [x, y, yaw]; expected finite numbers")
    return b


MAX_BASES = 4096  # bases one place() call scores (a batch the placement stage's grid also stays under)


def solve_pmp(
    reference: Reference,
    base,
    *,
    base_z: float | None = None,
    cost: str | dict = "manipulability",
    solver: dict | None = None,
    robot: dict | BaseModel | None = None,
    task: dict | BaseModel | None = None,
):
    """The PMP solution tracking ``reference`` from one base [x, y, yaw] in {R} (``base_z`` default:
    on the table): a ``SolveResult`` with q (1, T, n) (n: the robot's joints), errors and manipulability over time."""
    _is_reference(reference, "solve_pmp")
    b = _bases(base)
    robot_cfg, task_cfg = _robot_and_task(robot, task)
    model = load_robot(robot_cfg)
    z = _default_z(robot_cfg, task_cfg) if base_z is None else float(base_z)
    if len(b) != 1:
        raise InputError(f"solve_pmp: base has {len(b)} rows; expected one base (use place for several)")
    c = make_cost(cost if isinstance(cost, dict) else {"name": cost}, model)
    return _solver(solver).solve(model, c, base_matrix(b, z), reference)


def place(
    reference: Reference,
    bases,
    *,
    base_z: float | None = None,
    cost: str | dict = "manipulability",
    solver: dict | None = None,
    robot: dict | BaseModel | None = None,
    task: dict | BaseModel | None = None,
    err_pos_max_mm: float = CRITERIA.err_pos_max_mm,
    err_rot_max_deg: float = CRITERIA.err_rot_max_deg,
    keep_out_radius: float = CRITERIA.keep_out_radius,
    score: str = CRITERIA.score,
):
    """Score the given bases (N, 3) [x, y, yaw] in {R} for ``reference`` in one batch, as the
    placement stage does: an ``Evaluation`` with score (time-averaged manipulability, NaN where
    infeasible), feasible, reason and the maximum tracking errors. ``score``: ``sqrt_det`` (the
    default) or ``det`` (the paper's: the average of det(J J^T))."""
    _is_reference(reference, "place")
    _bases(bases)  # before the robot is loaded: a bad batch is refused at once
    robot_cfg, task_cfg = _robot_and_task(robot, task)
    model = load_robot(robot_cfg)
    s = _solver(solver)
    given = {
        "err_pos_max_mm": err_pos_max_mm,
        "err_rot_max_deg": err_rot_max_deg,
        "keep_out_radius": keep_out_radius,
        "score": score,
    }
    try:
        crit = PlacementCriteria(**given)
    except ValidationError as e:
        raise ConfigError(format_validation_error(e, prefix="place", raw=given, model=PlacementCriteria)) from None
    problem = PlacementProblem(
        robot=model,
        cost=make_cost(cost if isinstance(cost, dict) else {"name": cost}, model),
        solver=s,
        reference=reference,
        base_z=_default_z(robot_cfg, task_cfg) if base_z is None else float(base_z),
        keep_out_xy=keep_out_points(task_cfg, np.asarray(reference.p)),
        keep_out_radius=crit.keep_out_radius,
        err_pos_max=crit.err_pos_max,
        err_rot_max=crit.err_rot_max,
        transient_s=s.params.transient_s,
        score_measure=crit.score,
    )
    return problem.evaluate(_bases(bases))


def replay_trial(
    t,
    q,
    d,
    base,
    *,
    displacement=(0.0, 0.0, 0.0),
    base_z: float | None = None,
    controller: str | dict = "joint_impedance",
    replay: dict | BaseModel | None = None,
    robot: dict | BaseModel | None = None,
    task: dict | BaseModel | None = None,
):
    """One MuJoCo replay trial of a joint trajectory q (T, n) rad (n: the robot's joints) at times t (T,) s with finger
    distance d (T,) m, the robot standing at ``base`` [x, y, yaw] in {R} (exactly: no base or
    encoder error), the box nominally at task.part_start (``replay.held_nominal``) and displaced
    from there by ``displacement`` [dx m, dy m, dyaw rad]: a ``TrialResult``
    (success, checks, q, tau, wrench, box_pose over time)."""
    robot_cfg, task_cfg = _robot_and_task(robot, task)
    n = load_robot(robot_cfg).n
    t, q, d = np.asarray(t, float), np.asarray(q, float), np.asarray(d, float)
    if t.ndim != 1 or q.shape != (len(t), n) or d.shape != (len(t),):
        raise InputError(
            f"replay_trial: t {t.shape}, q {q.shape}, d {d.shape}; expected (T,), (T, {n}), (T,) "
            f"(the {robot_cfg.name} has {n} joints)"
        )
    if not (np.isfinite(t).all() and np.isfinite(q).all() and np.isfinite(d).all()):
        raise InputError("replay_trial: t, q or d holds NaN or inf; expected finite numbers")
    z = _default_z(robot_cfg, task_cfg) if base_z is None else float(base_z)
    T_R_S = base_matrix(_bases(base), z)[0]
    rep = replay if isinstance(replay, BaseModel) else ReplayConfig(**(replay or {}))
    ctrl = controller if isinstance(controller, dict) else {"name": controller}
    ctrl = registry.validate_section("controller", ctrl)
    box_start = nominal_held_start(rep, t, q, d, T_R_S, task_cfg, robot_cfg)  # as the replay stage
    room = release_room_s(task_cfg)  # a felt release's held clock (the replay stage's room)
    plan = ReplayPlan(
        task=task_cfg,
        robot=robot_cfg,
        replay=rep.model_copy(update={"settle_s": rep.settle_s + room}) if room else rep,
        adapt_room_s=room,
        controller=ctrl,
        plugin_dirs=[],
        T_W_S_true=T_W_R(task_cfg) @ T_R_S,
        dq_true=np.zeros(n),
        dq_est=np.zeros(n),
        t=t,
        q_hat=q,
        qd_hat=np.gradient(q, t, axis=0) if len(t) > 1 else np.zeros_like(q),
        d=d,
        box_start=box_start,
    )
    return run_trials(plan, np.asarray(displacement, float)[None], workers=1)[0]
