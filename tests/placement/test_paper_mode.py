"""Paper mode runs the paper's formulas: the placement score is the task average of det(J J^T), the
PMP step is q_dot = A (J^T K (x_G - x) - k_h grad h) with h = -w det(J J^T) and nothing added, and
``+experiment=paper`` sets both (and the paper's base search, EM start and filter) on the real config.

The references here are independent of the solver's fused kernel: the Jacobian of
pytorch_kinematics (``robot.jacobian``), and grad h by central differences of det(J J^T)."""

import json
import subprocess

import numpy as np
import pytest
import torch

import lfd.kinematics.costs  # noqa: F401  (registers the costs)
import lfd.kinematics.pmp  # noqa: F401  (registers the solver)
import lfd.placement.optimisers  # noqa: F401  (registers the grid)
from lfd import composition, registry
from lfd.composition import compose_checked
from lfd.geometry.so3 import so3_log
from lfd.kinematics.costs import make_cost
from lfd.kinematics.pmp import PMPParams
from lfd.kinematics.robot import load_robot
from lfd.placement.problem import PlacementProblem
from lfd.testing.placement import synthetic_reference

PAPER_LAW = dict(law="pmp", feedforward=False, project_cost=False, cost_limit=False)


@pytest.fixture(scope="module")
def robot():
    return load_robot()


def _det_jjt(robot, q):
    J = robot.jacobian(np.atleast_2d(q)).numpy()
    return np.linalg.det(J @ np.swapaxes(J, 1, 2))


def _problem(robot, score, solver=None):
    ref = synthetic_reference(duration=2.0, rate=50.0)
    solver = registry.build("solver", {"name": "pmp", **(solver or {})})
    return PlacementProblem(
        robot=robot,
        cost=make_cost({"name": "manipulability"}, robot),
        solver=solver,
        reference=ref,
        base_z=0.0,
        keep_out_xy=np.zeros((0, 2)),
        keep_out_radius=0.0,
        err_pos_max=1.0,
        err_rot_max=1.0,
        transient_s=0.0,
        score_measure=score,
    )


@pytest.mark.parametrize("law", [{}, PAPER_LAW])
def test_det_score_is_the_task_mean_of_det_jjt(robot, law):
    bases = np.array([[-0.55, 0.0, 0.0], [-0.45, 0.25, -0.4]])
    ev = _problem(robot, "det", law).evaluate(bases)
    q = ev.solve.q  # (B, T, 7)
    det = np.stack([_det_jjt(robot, qb) for qb in q])  # (B, T), pytorch_kinematics' Jacobian
    assert ev.feasible.all()
    np.testing.assert_allclose(ev.score, det.mean(1), rtol=1e-9)
    # and it is not the project's measure, whose mean is that of sqrt(det)
    sq = _problem(robot, "sqrt_det", law).evaluate(bases)
    np.testing.assert_allclose(sq.score, np.sqrt(det).mean(1), rtol=1e-9)
    assert np.all(np.abs(ev.score - sq.score) > 1e-3)


def _paper_step(robot, q, pG, RG, dt, P, weight):
    """q + dt * A (J^T [k_l (p_G - p); k_r R log(R^T R_G)] - k_h grad h), h = -weight det(J J^T)."""
    T = robot.fk(q[None]).numpy()[0]
    J = robot.jacobian(q[None]).numpy()[0]
    R, p = T[:3, :3], T[:3, 3]
    Pi = np.concatenate([P.k_l * (pG - p), P.k_r * R @ so3_log(R.T @ RG)])
    eps = 1e-6
    grad = np.array(
        [
            (-weight * _det_jjt(robot, q + eps * e)[0] + weight * _det_jjt(robot, q - eps * e)[0]) / (2 * eps)
            for e in np.eye(7)
        ]
    )
    return q + dt * P.gains * (J.T @ Pi - P.k_h * grad)


def _state(robot, seed):
    """A random posture within the limits and a target ~2 mm / 3 mrad away from its tool pose."""
    rng = np.random.default_rng(seed)
    lo, hi = np.maximum(robot.q_lower, -2.5), np.minimum(robot.q_upper, 2.5)
    q = rng.uniform(lo * 0.8, hi * 0.8)
    T = robot.fk(q[None]).numpy()[0]
    from lfd.geometry.so3 import so3_exp

    return q, T[:3, 3] + rng.normal(0, 0.002, 3), so3_exp(rng.normal(0, 0.003, 3)) @ T[:3, :3]


def _run_step(robot, P, q, pG, RG, dt, backend):
    """One step of the solver's ``backend`` from q to the target (pG, RG) in {S}."""
    from lfd.kinematics.backend_numpy import NumpyBackend
    from lfd.kinematics.backend_torch import TorchEager

    cost = make_cost({"name": "manipulability"}, robot)
    ff = 1.0 if P.feedforward else 0.0
    if backend == "numpy":
        b = NumpyBackend(robot, cost, P)
        with np.errstate(divide="ignore"):
            out = b.step(
                b.state(q[None]),
                pG[:, None].copy(),
                np.asarray(RG)[..., None].copy(),
                np.zeros((6, 1)),
                dt,
                b.gains(np.array([P.k_h])),
                ff,
            )
        return out[0][:, 0]
    t64 = lambda x: torch.as_tensor(np.asarray(x, float))  # noqa: E731
    b = TorchEager(robot, cost, P)
    return b.step(
        t64(q[None]), t64(pG[None]), t64(RG[None]), t64(np.zeros((1, 6))), dt, b.gains(np.array([P.k_h])), ff
    )[0].numpy()[0]


@pytest.mark.parametrize("seed", [0, 1, 2])
@pytest.mark.parametrize("backend", ["numpy", "torch"])
def test_paper_law_step_is_the_formula(robot, seed, backend):
    # k_h small enough that no velocity limit binds (at k_h = 1 the cost term alone moves a joint at
    # ~25 rad/s here: see the next test for the step at a limit)
    P = PMPParams(**PAPER_LAW, k_h=0.02)
    weight = make_cost({"name": "manipulability"}, robot).params.weight
    q, pG, RG = _state(robot, seed)
    dt = 1e-4  # and no position limit
    got = _run_step(robot, P, q, pG, RG, dt, backend)
    want = _paper_step(robot, q, pG, RG, dt, P, weight)
    assert np.all(np.abs((want - q) / dt) < 0.9 * robot.qd_max)  # the limits stayed out of it
    np.testing.assert_allclose(got - q, want - q, rtol=1e-6, atol=1e-12)
    # the project's additions change the step on the same state: each one is really switched off
    for extra in ({"project_cost": True}, {"cost_limit": True, "cost_speed": 0.01}):
        other = _run_step(robot, P.model_copy(update=extra), q, pG, RG, dt, backend)
        assert np.abs(other - got).max() > 1e-3 * np.abs(got - q).max(), extra


def test_paper_law_at_a_velocity_limit_scales_the_whole_vector(robot):
    """At a limit the paper's sum is scaled as one vector: the step keeps the formula's direction."""
    P = PMPParams(**PAPER_LAW)
    weight = make_cost({"name": "manipulability"}, robot).params.weight
    q, pG, RG = _state(robot, 0)  # the cost term alone asks for ~25 rad/s here
    dt = 1e-5
    want = (_paper_step(robot, q, pG, RG, dt, P, weight) - q) / dt
    got = (_run_step(robot, P, q, pG, RG, dt, "numpy") - q) / dt
    ratio = np.abs(want / robot.qd_max).max()
    assert ratio > 1.5  # the limit binds
    np.testing.assert_allclose(got, want / ratio, rtol=1e-6, atol=1e-9)


def test_paper_mode_sets_the_paper_formulas_and_composes_with_other_implementations():
    composition.discover(["plugins"])
    cfg = compose_checked(["+experiment=paper"])
    s = cfg.solver
    assert (s.law, s.feedforward, s.project_cost, s.cost_limit) == ("pmp", False, False, False)
    assert (cfg.cost.name, cfg.base_optimiser.score, cfg.base_optimiser.refine) == ("manipulability", "det", "none")
    assert (cfg.regressor.select, cfg.regressor.init, cfg.regressor.coarse, cfg.filter.smoothing.order) == (
        False,
        "time",
        1,
        1,
    )
    assert (cfg.base_optimiser.nx, cfg.replay.n_trials) == (10, 30)  # and the paper's sizes
    # the first-order law is stable at its stiffer gains: k dt as at the project's gains
    d = PMPParams()
    assert s.k_l * s.max_dt == pytest.approx(d.k_l * d.max_dt) and s.k_r * s.converge_dt == pytest.approx(
        d.k_r * d.converge_dt
    )
    assert s.k_l > d.k_l and s.k_h < d.k_h
    # the project's defaults are the other side of every difference
    dflt = compose_checked([])
    assert (dflt.solver.law, dflt.solver.feedforward, dflt.solver.project_cost, dflt.solver.cost_limit) == (
        "gauss_newton",
        True,
        True,
        True,
    )
    assert (dflt.base_optimiser.score, dflt.base_optimiser.refine, dflt.regressor.select) == ("sqrt_det", "cmaes", True)
    # gmr- and se3_dls-only values stay off other implementations
    other = compose_checked(["+experiment=paper", "regressor=promp", "filter=kabsch"])
    assert (other.regressor.name, other.filter.name, other.solver.law) == ("promp", "kabsch", "pmp")
    small = compose_checked(["+experiment=paper", "scale=smoke"])
    assert (small.base_optimiser.nx, small.demos.n_trials, small.base_optimiser.score) == (3, 2, "det")


def test_every_mode_composes_and_sets_only_keys_its_implementations_have():
    composition.discover(["plugins"])
    modes = sorted(p.stem for p in (composition.CONF_DIR / "mode").glob("*.yaml"))
    assert {"project", "paper", "paper_score", "paper_law", "paper_grid", "paper_em", "paper_filter"} <= set(modes)
    for m in modes:
        compose_checked([f"mode={m}"])
        compose_checked([f"mode={m}", "regressor=promp", "filter=kabsch"])
    assert compose_checked(["mode=project"]).model_dump() == compose_checked([]).model_dump()


@pytest.mark.slow
def test_paper_mode_runs_end_to_end_at_the_smoke_size(lfd_cli, tmp_path):
    """The real CLI: the placement's score is the mean of det(J J^T) along the plan it wrote."""
    run = tmp_path / "run"
    # one grid base that the smoke reference can reach, so that the stiff first-order law runs once
    r = subprocess.run(
        [
            lfd_cli,
            "+experiment=paper",
            "scale=smoke",
            "demos.duration=8",  # the shortest trial: the stiff law takes 6000 steps a second of it
            "replay.n_trials=1",
            "base_optimiser.nx=1",
            "base_optimiser.ny=1",
            "base_optimiser.x_range=[-0.01,0.01]",
            "base_optimiser.y_range=[0.59,0.61]",
            f"run_dir={run}",
            f"cache_dir={tmp_path / 'cache'}",
        ],
        capture_output=True,
        text=True,
        timeout=900,
    )
    assert r.returncode == 0, r.stderr[-2000:]
    summary = json.loads((run / "summary.json").read_text())
    pl = summary["placement"]
    assert pl["status"] == "ok" and pl["score_measure"] == "det" and pl["refine"] == "none"
    import lfd

    placement = lfd.load_run(run).artefacts["placement"]["placement"]
    det = _det_jjt(load_robot(), placement.q)
    assert pl["best_score"] == pytest.approx(det.mean(), rel=1e-9)
    assert pl["tracking_err_mm_max"] <= 1.0
    assert summary["replay"]["n_trials"] == 1
