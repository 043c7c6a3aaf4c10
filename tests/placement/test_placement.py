"""Base placement: candidates, feasibility, CMA-ES, and the stage end to end (eager, small grid)."""

import json

import numpy as np
import pytest

import lfd.kinematics.costs  # noqa: F401  (register before the per-test registry snapshot)
import lfd.kinematics.pmp  # noqa: F401
import lfd.placement.optimisers  # noqa: F401
from lfd.placement.optimisers import GridOptimiser, GridParams, _cma
from lfd.placement.problem import PlacementProblem, base_matrix
from lfd.testing.placement import synthetic_reference
from lfd.types import Reference


def short_ref(n=201, offset=(0.0, 0.0, 0.0)):
    r = synthetic_reference(duration=25.0, offset=offset)
    return Reference(t=r.t[:n], p=r.p[:n], R=r.R[:n], d=r.d[:n], cov=r.cov[:n], regressor="synthetic")


@pytest.fixture(scope="module")
def robot():
    from lfd.kinematics.robot import load_robot

    return load_robot()


def problem(robot, ref, **kw):
    from lfd.kinematics.costs import make_cost
    from lfd.kinematics.pmp import PMPParams, PMPSolver

    return PlacementProblem(
        robot=robot,
        cost=make_cost({"name": "manipulability"}, robot),
        solver=PMPSolver(PMPParams(compile=False, converge_s=2.0)),
        reference=ref,
        base_z=-0.05,
        keep_out_xy=np.zeros((1, 2)),
        keep_out_radius=kw.get("keep_out_radius", 0.2),
        err_pos_max=1e-3,
        err_rot_max=np.radians(0.5),
        transient_s=0.0,
    )


def test_base_matrix():
    T = base_matrix(np.array([[0.3, -0.2, np.pi / 2]]), -0.05)[0]
    np.testing.assert_allclose(T @ [1, 0, 0, 1], [0.3, 0.8, -0.05, 1], atol=1e-12)


def test_grid_bases_cover_the_paper_grid_and_face_the_task():
    g = GridOptimiser(GridParams())
    bases, shape = g.grid_bases(np.array([0.1, 0.0]))
    assert shape == (1, 10, 10) and bases.shape == (100, 3)
    assert bases[:, 0].min() == -1 and bases[:, 1].max() == 1
    heading = np.stack([np.cos(bases[:, 2]), np.sin(bases[:, 2])], 1)
    to_task = np.array([0.1, 0.0]) - bases[:, :2]
    np.testing.assert_allclose(np.sum(heading * to_task, 1), np.linalg.norm(to_task, axis=1), atol=1e-12)
    b2, s2 = GridOptimiser(GridParams(nx=3, ny=2, yaw=0.5, yaw_offsets=[0.0, 1.0])).grid_bases(np.zeros(2))
    assert s2 == (2, 2, 3) and np.allclose(b2[:6, 2], 0.5) and np.allclose(b2[6:, 2], 1.5)


def test_feasibility_reasons(robot):
    ref = short_ref()
    pb = problem(robot, ref)
    bases = np.array([[-0.45, -0.2, 0.4], [-0.1, 0.05, 0.0], [-2.0, 0.0, 0.0], [-0.4, 0.2, -0.4]])
    ev = pb.evaluate(bases)
    assert ev.reason[0] == "ok" and ev.feasible[0]
    assert ev.reason[1] == "keep_out" and np.isnan(ev.score[1])
    assert ev.reason[2] == "tracking" and ev.err_pos_max[2] > 0.3  # unreachable: reported, not raised
    assert np.all(ev.err_pos_max[ev.feasible] <= 1e-3)
    assert np.all(np.isfinite(ev.raw_score))
    assert pb.n_evaluated == 4 and len(pb.history) == 1


def test_single_candidate_is_padded(robot):
    ev = problem(robot, short_ref(51)).evaluate(np.array([[-0.45, -0.2, 0.4]]))
    assert ev.score.shape == (1,) and ev.solve.q.shape == (1, 51, 7)


def test_cmaes_minimises_a_quadratic_inside_the_grid_ranges():
    # the refinement's CMA-ES (the cmaes library, scaled coordinates): finds a minimum inside the ranges,
    # and one outside them on the boundary, every candidate inside [lo, hi] in x and y
    scale, lo, hi = np.array([0.3, 0.3, 0.3]), np.array([-0.5, -0.5]), np.array([0.5, 0.5])
    for target, expect in (([0.2, 0.1, -0.3], [0.2, 0.1, -0.3]), ([0.9, 0.1, 2.0], [0.5, 0.1, 2.0])):
        es = _cma(np.array([0.4, -0.4, 0.5]), scale, lo, hi, 12, np.random.default_rng(0))
        for _ in range(60):
            X = np.stack([es.ask() for _ in range(12)]) * scale
            assert (X[:, :2] >= lo - 1e-12).all() and (X[:, :2] <= hi + 1e-12).all()
            es.tell(list(zip(X / scale, np.sum((X - target) ** 2, 1))))
        np.testing.assert_allclose(es.mean * scale, expect, atol=2e-3)


def test_grid_params_validation():
    from lfd import registry
    from lfd.errors import ConfigError

    with pytest.raises(ConfigError, match="x_range"):
        registry.validate_section("base_optimiser", {"name": "grid", "x_range": [1.0, -1.0]})
    with pytest.raises(ConfigError, match="refine"):
        registry.validate_section("base_optimiser", {"name": "grid", "refine": "simplex"})


def _ctx(tmp_path, overrides):
    from lfd.composition import compose_checked
    from lfd.stage import Context

    cfg = compose_checked(
        [
            "solver.compile=false",
            "solver.converge_s=2.0",
            "base_optimiser.nx=4",
            "base_optimiser.ny=4",
            "base_optimiser.x_range=[-0.6,0.6]",
            "base_optimiser.y_range=[-0.6,0.6]",
            "base_optimiser.refine_rounds=2",
            "base_optimiser.refine_popsize=4",
            "progress=false",
        ]
        + overrides
    )
    return Context(cfg, tmp_path / "run", None)


@pytest.mark.slow
def test_stage_end_to_end(tmp_path):
    from lfd.stages.placement import run_placement

    ctx = _ctx(tmp_path, [])
    ref = short_ref(301)
    res = run_placement(ctx, {"regressor": {"reference": ref}})
    s = res.summary
    json.dumps(s)  # plain python types
    for k in (
        "grid",
        "best",
        "best_score",
        "sweep_s",
        "robot_steps_per_s",
        "tracking_err_mm_max",
        "tracking_err_deg_max",
        "manipulability_mean",
        "manipulability_mean_no_cost",
    ):
        assert k in s, k
    assert set(s["grid"]) >= {"x", "y", "score", "feasible"} and len(s["grid"]["x"]) == 16
    assert s["status"] == "ok" and s["n_feasible"] >= 1
    # at the chosen base: tracking after the initial transient within 1 mm and 0.5 deg
    assert s["tracking_err_mm_max"] <= 1.0 and s["tracking_err_deg_max"] <= 0.5
    assert s["manipulability_mean"] >= s["manipulability_mean_no_cost"]
    assert s["best_score"] >= np.nanmax([x for x in s["grid"]["score"] if x is not None]) - 1e-12
    p = res.artefacts["placement"]
    assert p.q.shape == (301, 7) and p.T_R_S.shape == (4, 4) and len(p.bases) == 16 + 2 * 4
    assert np.all(p.q >= -2 * np.pi) and np.isclose(p.T_R_S[2, 3], -0.05)
    np.testing.assert_allclose(p.T_R_S[:2, 3], p.best[:2])
    # the chosen joint solution puts the tool on the reference (independent FK path)
    from lfd.kinematics.robot import load_robot

    T_R_E = p.T_R_S @ load_robot().fk(p.q[::50]).numpy()
    np.testing.assert_allclose(T_R_E[:, :3, 3], ref.p[::50], atol=1e-3)
    for f in res.figures:
        assert (ctx.run_dir / f).stat().st_size > 10_000


def test_stage_unreachable_reference_reports_infeasible(tmp_path):
    from lfd.stages.placement import run_placement

    ctx = _ctx(tmp_path, ["base_optimiser.nx=2", "base_optimiser.ny=2"])
    ref = short_ref(31, offset=(0.0, 0.0, 3.0))  # 3 m above the table: out of reach of every base
    res = run_placement(ctx, {"regressor": {"reference": ref}})
    assert res.summary["status"] == "infeasible" and res.summary["best"] is None
    assert res.summary["n_feasible"] == 0 and not res.artefacts["placement"].feasible.any()
    assert np.all(np.isnan(res.artefacts["placement"].best))
    json.dumps(res.summary)


def test_compile_is_announced_before_it_starts(tmp_path, monkeypatch):
    """With solver.compile=true a line says what is compiled before the (possibly minute-long) build."""
    import torch

    from lfd.kinematics import pmp
    from lfd.stages.placement import solve_placement

    calls = []

    def fake_compile(fn, **kw):  # the build itself is another test's business: record when it happens
        calls.append(len(lines))
        return fn

    lines = []
    monkeypatch.setattr(torch, "compile", fake_compile)
    monkeypatch.setattr(pmp, "compile_unavailable", lambda: None)
    ctx = _ctx(
        tmp_path, ["solver.compile=true", "base_optimiser.nx=2", "base_optimiser.ny=1", "base_optimiser.refine=none"]
    )
    solve_placement(ctx.cfg, short_ref(21), np.random.default_rng(0), echo=lines.append)
    assert lines[0].startswith("placement: compiling the solver step with torch.compile")
    assert calls and calls[0] == 1  # announced, then built
    assert lines[1].startswith("placement: step compiled/loaded in")
