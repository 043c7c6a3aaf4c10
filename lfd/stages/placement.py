"""Stage ``placement``: the base pose that maximises manipulability along the whole reference.

inputs["regressor"]["reference"] (a Reference in {R}) -> artefacts {"placement": Placement}.
Reads config sections robot, cost, solver, base_optimiser, task.
"""

from __future__ import annotations

import logging
import time

import numpy as np

from lfd import registry
from lfd.errors import InputError
from lfd.kinematics.costs import make_cost
from lfd.kinematics.pmp import compile_unavailable
from lfd.kinematics.robot import load_robot
from lfd.placement import HEATMAP, plots
from lfd.placement.problem import PlacementProblem, base_matrix
from lfd.progress import calls_progress
from lfd.stage import StageResult, StageSpec
from lfd.types import Placement, Reference

log = logging.getLogger("lfd.placement")


def _f(x):
    x = float(x)
    return x if np.isfinite(x) else None


def base_height(cfg) -> float:
    """Base height in {R}: robot.base_z, or on the table (task.table_height - {R} height above the floor)."""
    if cfg.robot.base_z is not None:
        return float(cfg.robot.base_z)
    return float(cfg.task.table_height - cfg.task.p_W_R[2])


def keep_out_points(task, ref_p: np.ndarray) -> np.ndarray:
    """(x, y) in {R} the base must keep away from: receptacle, box start, the reference path."""
    pts = [np.zeros((1, 2)), ref_p[:, :2]]
    if task is not None:
        pts.append(np.asarray(task.part_start[:2], float)[None])
    return np.concatenate(pts)


def solve_placement(cfg, reference, rng: np.random.Generator, echo=lambda s: None, progress=None):
    """Everything but the figures; returns (Placement, summary dict, extras for plots)."""
    robot = load_robot(cfg.robot)
    cost = make_cost(cfg.cost, robot)
    solver = registry.build("solver", cfg.solver)
    opt = registry.build("base_optimiser", cfg.base_optimiser)
    P = opt.params
    z = base_height(cfg)
    task = cfg.task
    problem = PlacementProblem(
        robot=robot,
        cost=cost,
        solver=solver,
        reference=reference,
        base_z=z,
        keep_out_xy=keep_out_points(task, np.asarray(reference.p)),
        keep_out_radius=P.keep_out_radius,
        err_pos_max=P.err_pos_max,
        err_rot_max=P.err_rot_max,
        transient_s=solver.params.transient_s,
        score_measure=P.score,
    )

    compile_s = 0.0
    if solver.params.compile and compile_unavailable() is None:
        # compile (or load from inductor's disk cache) outside the timed sweep; say so first: on a new
        # machine this takes a minute or more
        echo(
            "placement: compiling the solver step with torch.compile (inductor, C++; about 1-2 min on a new "
            "machine, seconds once cached; solver.compile=false skips it) ..."
        )
        t0 = time.perf_counter()
        n = min(3, len(reference.t))
        warm = Reference(
            t=reference.t[:n], p=reference.p[:n], R=reference.R[:n], d=reference.d[:n], cov=reference.cov[:n]
        )
        cp = solver.params
        solver.params = cp.model_copy(update={"converge_s": cp.converge_dt})
        try:
            solver.solve(robot, cost, base_matrix(np.array([[-0.5, 0, 0], [-0.6, 0, 0]]), z), warm)
        finally:
            solver.params = cp
        compile_s = time.perf_counter() - t0
        echo(f"placement: step compiled/loaded in {compile_s:.1f} s")

    with calls_progress(problem, "evaluate", progress, "placement rounds", P.rounds):
        res = opt.optimise(problem, rng, log=echo)
    grid = res.grid
    all_ev = [grid] + list(res.rounds)
    bases_all = np.concatenate([e.bases for e in all_ev])
    score_all = np.concatenate([e.score for e in all_ev])
    feas_all = np.concatenate([e.feasible for e in all_ev])
    reasons = {r: int(np.sum(np.asarray(grid.reason) == r)) for r in ("ok", "keep_out", "tracking", "limits")}
    grid_summary = {
        "x": grid.bases[:, 0].round(6).tolist(),
        "y": grid.bases[:, 1].round(6).tolist(),
        "yaw": grid.bases[:, 2].round(6).tolist(),
        "score": [_f(s) for s in grid.score],
        "feasible": [bool(f) for f in grid.feasible],
        "reason": list(grid.reason),
    }
    steps_per_s = grid.solve.robot_steps / grid.solve.solve_s if grid.solve.solve_s > 0 else float("nan")
    T = len(reference.t)
    summary = {
        "grid": grid_summary,
        "grid_shape": list(res.grid_shape),
        "n_feasible": int(grid.feasible.sum()),
        "infeasible_reasons": reasons,
        "base_z": z,
        "sweep_s": round(res.sweep_s, 3),
        "refine_s": round(res.refine_s, 3),
        "compile_s": round(compile_s, 3),
        "robot_steps_per_s": _f(steps_per_s),
        "refine": P.refine,
        "refine_rounds": len(res.rounds),
        "best_from": res.best_from,
        "cost": cfg.cost.name,
        "score_measure": problem.score_measure,
    }
    if grid.feasible.any():
        i = int(np.nanargmax(grid.score))
        summary["best_grid"] = {
            "x": float(grid.bases[i, 0]),
            "y": float(grid.bases[i, 1]),
            "yaw": float(grid.bases[i, 2]),
            "score": float(grid.score[i]),
        }
    nanT = np.full(T, np.nan)
    if res.best is None:
        echo("placement: no feasible base (every candidate is unreachable, off the reference or keep-out)")
        e_best = np.nanargmin(grid.err_pos_max) if np.isfinite(grid.err_pos_max).any() else 0
        summary.update(
            {
                "status": "infeasible",
                "best": None,
                "best_score": None,
                "tracking_err_mm_max": None,
                "tracking_err_deg_max": None,
                "manipulability_mean": None,
                "manipulability_mean_no_cost": None,
                "closest_candidate": {
                    "x": float(grid.bases[e_best, 0]),
                    "y": float(grid.bases[e_best, 1]),
                    "err_mm": _f(grid.err_pos_max[e_best] * 1e3),
                },
            }
        )
        placement = Placement(
            bases=bases_all,
            score=score_all,
            feasible=feas_all,
            best=np.full(3, np.nan),
            T_R_S=np.full((4, 4), np.nan),
            t=np.asarray(reference.t),
            q=np.full((T, robot.n), np.nan),
            qd=np.full((T, robot.n), np.nan),
            d=np.asarray(reference.d),
            manipulability=nanT,
            err_pos=nanT,
            err_rot=nanT,
        )
        return placement, summary, {"res": res, "robot": robot, "final": None, "task": task, "P": P}

    # the chosen base, with the cost and (same run, same batch) with k_h = 0, i.e. cost = none
    final = problem.evaluate(np.stack([res.best, res.best]), k_h_scale=np.array([1.0, 0.0]), keep=False)
    sol = final.solve
    keep = sol.t - sol.t[0] >= solver.params.transient_s
    summary.update(
        {
            "status": "ok",
            "best": {"x": float(res.best[0]), "y": float(res.best[1]), "yaw": float(res.best[2])},
            "best_score": float(final.raw_score[0]),
            "best_feasible": bool(final.feasible[0]),
            "tracking_err_mm_max": float(sol.err_pos[0, keep].max() * 1e3),
            "tracking_err_deg_max": float(np.degrees(sol.err_rot[0, keep].max())),
            "tracking_err_mm_rms": float(np.sqrt(np.mean(sol.err_pos[0, keep] ** 2)) * 1e3),
            "manipulability_mean": float(sol.manipulability[0].mean()),
            "manipulability_mean_no_cost": float(sol.manipulability[1].mean()),
            "no_cost_tracking_err_mm_max": float(sol.err_pos[1, keep].max() * 1e3),
            "vel_saturated_frac": float(sol.vel_saturated[0]),
            "limit_hit": bool(sol.limit_hit[0]),
            "q0": sol.q0[0].round(6).tolist(),
        }
    )
    placement = Placement(
        bases=bases_all,
        score=score_all,
        feasible=feas_all,
        best=res.best.copy(),
        T_R_S=base_matrix(res.best[None], z)[0],
        t=np.asarray(reference.t),
        q=sol.q[0],
        qd=sol.qd[0],
        d=np.asarray(reference.d),
        manipulability=sol.manipulability[0],
        err_pos=sol.err_pos[0],
        err_rot=sol.err_rot[0],
    )
    return placement, summary, {"res": res, "robot": robot, "final": final, "task": task, "P": P}


def make_figures(ctx, placement, extras, reference) -> list[str]:
    res, robot, final, task, P = extras["res"], extras["robot"], extras["final"], extras["task"], extras["P"]
    out = []
    best = placement.best if np.all(np.isfinite(placement.best)) else None
    p = plots.heatmap(
        ctx.figure_path(HEATMAP),
        res.grid,
        res.grid_shape,
        res.rounds,
        best,
        np.asarray(reference.p),
        task=task,
        keep_out_radius=0.0,
    )
    out.append(p)
    if final is not None:
        sol = final.solve
        out.append(
            plots.joints(
                ctx.figure_path("placement_q.png"),
                sol.t,
                sol.q[0],
                robot.q_lower,
                robot.q_upper,
                sol.qd[0],
                robot.qd_max,
                getattr(robot, "continuous", None),
            )
        )
        out.append(
            plots.manipulability(
                ctx.figure_path("placement_manipulability.png"),
                sol.t,
                sol.manipulability[0],
                sol.manipulability[1],
                label=f"cost = {ctx.cfg.cost.name}",
            )
        )
        out.append(
            plots.tracking(
                ctx.figure_path("placement_tracking.png"),
                sol.t,
                sol.err_pos[0],
                sol.err_rot[0],
                P.err_pos_max_mm,
                P.err_rot_max_deg,
            )
        )
    return [str(p.relative_to(ctx.run_dir)) for p in out]


def run_placement(ctx, inputs) -> StageResult:
    try:
        reference = inputs["regressor"]["reference"]
    except KeyError:
        raise InputError(
            "placement: inputs['regressor']['reference'] missing; expected the regressor stage's Reference"
        ) from None
    placement, summary, extras = solve_placement(
        ctx.cfg, reference, ctx.rng("placement"), echo=log.info, progress=ctx.progress
    )
    figures = make_figures(ctx, placement, extras, reference) if getattr(extras["P"], "figures", True) else []
    return StageResult(artefacts={"placement": placement}, summary=summary, figures=figures)


SPEC = StageSpec("placement", ("cost", "solver", "base_optimiser", "robot", "task"), ("regressor",), run_placement)
