"""Stage ``replay``: the robot replays q_hat(t) in MuJoCo, N displaced trials, success and haptics.

Inputs: ``placement.placement`` (q_hat(t), d(t), T_R_S), ``calibration.calibration`` (dq, the
re-estimated base, and the simulated robot's true errors), ``regressor.reference`` (wrench
statistics of the demonstrations). The plan the trials run (the robot at its true base, the controller
with the calibration's estimates): ``lfd.stages.replay_plan``; the ``Replay`` artefact and the summary
made of the trials: ``lfd.stages.replay_summary``.
"""

from __future__ import annotations

import logging
import time

import numpy as np

from lfd.analysis.adaptation_plots import plot_correction_path
from lfd.analysis.haptics import plot_wrench_band
from lfd.errors import LfdError
from lfd.placement import require_feasible
from lfd.sim.accuracy import release_errors
from lfd.sim.adapter import grasp_window
from lfd.sim.displacement import demonstrated_spread, sample_displacements
from lfd.sim.plots import plot_displacement
from lfd.sim.pool import run_trials
from lfd.sim.render import render_trial
from lfd.sim.situations import observes, perceiving, run_situations
from lfd.sim.true_arm import TrueArm, draw_sim_robot
from lfd.stage import StageResult, StageSpec
from lfd.stages.calibration import calibration_errors
from lfd.stages.replay_plan import prepare_plan
from lfd.stages.replay_summary import (
    collect,
    displacement_summary,
    ft_sensor_sides,
    held_nominal_summary,
    physics_summary,
    summarize,
    velocity_loop_summary,
)

log = logging.getLogger("lfd.replay")


def run_replay(ctx, inputs) -> StageResult:
    cfg = ctx.cfg
    placement = require_feasible(inputs["placement"]["placement"], "replay", ctx.result_dir("placement"))
    cal = inputs["calibration"]["calibration"]
    reference = inputs.get("regressor", {}).get("reference")
    truth = draw_sim_robot(cfg.robot_error, placement.T_R_S, cfg.robot)
    # the trials' sensor noise and physics draws follow the robot too: two robots of one run seed (an
    # evaluation's clusters) do not share them
    world_seed = int(
        np.random.default_rng([int(ctx.rng("replay-world").integers(2**31)), int(cfg.robot_error.seed)]).integers(2**31)
    )
    plan, retarget_err = prepare_plan(cfg, placement, cal, seed=world_seed, truth=truth, reference=reference)
    loop = velocity_loop_summary(cfg, placement)
    if loop["loop_gain_max"] > loop["rule_max"]:  # a law that composes but will chatter: say so before it runs
        log.warning(
            f"replay: the controller's damping on the encoders' velocity estimate has a loop gain of "
            f"{loop['loop_gain_max']:.2f} on joint {loop['joint']} at t = {loop['at_t_s']:.1f} s (rule: <= "
            f"{loop['rule_max']:g}; docs/robots.md): the torque-rate limit acts on tens (near 0.5) to thousands "
            "(near 1) of steps a trial"
        )
    dcfg = cfg.replay.displacement
    spread = demonstrated_spread(cfg.demos, cfg.task) if dcfg.distribution == "demonstrated" else None
    disp = sample_displacements(dcfg, cfg.replay.n_trials, ctx.rng("replay"), spread)
    t0 = time.perf_counter()
    if cfg.replay.situations.enabled or cfg.replay.perception == "mocap":
        return run_replay_situations(ctx, cfg, plan, placement, cal, reference, inputs, truth, disp, t0, spread, loop)
    results = run_trials(plan, disp, progress=lambda it, total: ctx.progress(it, desc="replay", total=total))
    wall = time.perf_counter() - t0
    rep = collect(results)
    adaptation = cfg.adaptation
    extra = {
        "retarget_error_max": retarget_err,
        "controller": cfg.controller.name,
        "adaptation": {"policy": "none"}
        if adaptation.name == "none"
        else {
            "policy": adaptation.name,
            "params": adaptation.model_dump(),
            "trials_with_events": int(sum(bool(r.adaptation and r.adaptation["events"]) for r in results)),
        },
        "held_nominal": held_nominal_summary(cfg, plan),
        "perception": observes(
            (reference.regressor if reference is not None else "") or cfg.regressor.name, "blind", None
        ),
        "displacement": displacement_summary(dcfg, spread),
    }
    extra["ft_sensor"] = ft_sensor_sides(cfg, plan.ft_sensor)
    extra["physics"] = physics_summary(plan)
    extra["velocity_loop"] = loop
    summary, _ = summarize(
        results,
        rep,
        reference,
        wall,
        calibration_errors(cal, placement.T_R_S),
        extra,
        crit=cfg.task,
        t_release=grasp_window(plan)[1],
    )
    acc = release_errors(plan, placement, results, TrueArm(truth, cfg.robot, cfg.task))
    if acc:  # how far the true robot put the tool and the box at the release (calibration's effect)
        for trial, a in zip(summary["trials"], acc.pop("trials")):
            trial["release"] = a
        summary["release"] = acc
    figures = []
    rel = lambda p: str(p.relative_to(ctx.run_dir))  # noqa: E731
    p = ctx.figure_path("replay_displacement.png")
    plot_displacement(p, rep.displacement, rep.success)
    figures.append(rel(p))
    if reference is not None and reference.wrench_mean is not None:
        p = ctx.figure_path("replay_wrench.png")
        k = int(rep.success.sum())
        plot_wrench_band(
            p,
            reference.t,
            reference.wrench_mean,
            reference.wrench_cov,
            rep.t,
            rep.wrench,
            rep.success,
            title=f"Wrench on {{R}}: demonstration mean ±2σ vs {len(results)} replays "
            f"({k} seated, {cfg.controller.name}, calibration {cal.method})",
        )
        figures.append(rel(p))
    if rep.adapt_offset is not None:
        p = ctx.figure_path("replay_adaptation_path.png")
        plot_correction_path(
            p,
            rep.adapt_t,
            rep.adapt_offset,
            rep.success,
            [r.adaptation["events"] for r in results],
            clearance_mm=cfg.task.clearance * 1e3,
            title=f"adaptation={adaptation.name}: correction of the tool in the receptacle's plane, "
            f"{int(rep.success.sum())} of {len(results)} seated",
        )
        figures.append(rel(p))
    if cfg.replay.render_frames > 0:
        p = ctx.figure_path("replay_frames.png")
        try:
            render_trial(plan, disp[0], cfg.replay.render_frames, p)
            figures.append(rel(p))
        except Exception as e:  # no GL context on this machine: the numbers do not depend on it
            summary["render_error"] = f"{type(e).__name__}: {e}"
    return StageResult(artefacts={"replay": rep}, summary=summary, figures=figures)


def run_replay_situations(
    ctx, cfg, plan, placement, cal, reference, inputs, truth, disp, t0, spread=None, loop=None
) -> StageResult:
    """Every trial in its own drawn situation (``replay.situations``, lfd.sim.situations), or, with
    ``replay.perception=mocap`` and no situations, every trial with the box seen where it lies."""
    sc = cfg.replay.situations if cfg.replay.situations.enabled else perceiving(cfg.replay.situations)
    seed = sc.seed if sc.seed is not None else int(ctx.rng("replay-situations").integers(2**31))
    results, sit = run_situations(
        cfg,
        plan,
        placement,
        cal,
        reference,
        inputs["regressor"].get("gmm"),
        truth,
        disp,
        np.random.default_rng(seed),
        progress=lambda it, total: ctx.progress(it, desc="replay", total=total),
        sc=sc,
    )
    if not results:
        raise LfdError(
            f"replay: all {sit['n_drawn']} situations infeasible ({sit['infeasible_reasons']}); expected "
            "frames within the robot's reach at its base (smaller replay.situations magnitudes)"
        )
    rep = collect(results)
    extra = {
        "controller": cfg.controller.name,
        "situations": sit,
        "physics": physics_summary(plan),
        "velocity_loop": loop,
        "ft_sensor": ft_sensor_sides(cfg, plan.ft_sensor),
        "perception": sit["perception"],
        "held_nominal": held_nominal_summary(cfg, plan),
        "displacement": displacement_summary(cfg.replay.displacement, spread),
    }
    # each situation re-plans its reference, so there is no one release time: seat times on the trial's clock only
    summary, _ = summarize(
        results,
        rep,
        reference,
        time.perf_counter() - t0,
        calibration_errors(cal, placement.T_R_S),
        extra,
        crit=cfg.task,
    )
    p = ctx.figure_path("replay_displacement.png")
    plot_displacement(p, rep.displacement, rep.success)
    return StageResult(artefacts={"replay": rep}, summary=summary, figures=[str(p.relative_to(ctx.run_dir))])


SPEC = StageSpec(
    "replay",
    ("controller", "adaptation", "robot", "task", "replay", "robot_error", "ft_sensor"),
    ("regressor", "placement", "calibration"),
    run_replay,
)
