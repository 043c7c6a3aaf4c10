"""Stage ``replay``: the robot replays q_hat(t) in MuJoCo, N displaced trials, success and haptics.

Inputs: ``placement.placement`` (q_hat(t), d(t), T_R_S), ``calibration.calibration`` (dq, the
re-estimated base, and the simulated robot's true errors), ``regressor.reference`` (wrench
statistics of the demonstrations). The robot stands at its *true* base with its *true* offsets;
the controller knows only the calibration's estimates: q_hat is retargeted to the estimated base
(same tool path in {R}) and the joint targets are q_hat - dq_est on the measured joints.
"""

from __future__ import annotations

import time

import numpy as np

from lfd.analysis.adaptation_plots import plot_correction_path
from lfd.analysis.haptics import haptic_mismatch, plot_wrench_band, wilson_interval
from lfd.analysis.insertion import insertion_metrics
from lfd.calibration.core import retarget
from lfd.calibration.methods import numpy_kinematics
from lfd.errors import LfdError
from lfd.kinematics.robot import RobotModel
from lfd.placement import require_feasible
from lfd.sim.accuracy import release_errors
from lfd.sim.adapter import grasp_window
from lfd.sim.box_start import nominal_box_start
from lfd.sim.displacement import demonstrated_spread, displacement_sigma, sample_displacements
from lfd.sim.plots import plot_displacement
from lfd.sim.pool import run_trials
from lfd.sim.render import render_trial
from lfd.sim.situations import observes, perceiving, run_situations
from lfd.sim.trial import ReplayPlan
from lfd.sim.true_arm import TrueArm, draw_sim_robot
from lfd.stage import StageResult, StageSpec
from lfd.stages.calibration import calibration_errors
from lfd.types import Replay
from lfd.world.ft_sensor import describe
from lfd.world.scene import CONDIM, SOLIMP, SOLREF, T_W_R


def prepare_plan(cfg, placement, cal, seed: int = 0, truth=None, reference=None):
    """ReplayPlan from the validated config and the artefacts: truth, retargeted q_hat, the controller and
    adaptation sections, the plugin folders the workers discover (``cfg.plugin_dirs``); ``seed``:
    the trials' sensor noise and physics draws (trial i: default_rng([seed, i])); ``truth``: the simulated
    robot (a ``RobotTruth``; None = drawn from ``cfg.robot_error``); ``reference``: the regressor's (its
    wrench statistics go to an adaptation policy)."""
    model = RobotModel(cfg.robot)
    truth = truth if truth is not None else draw_sim_robot(cfg.robot_error, placement.T_R_S, cfg.robot)
    if cal.dq_true is None or cal.T_R_S_true is None:
        dq_true, T_true = truth.dq, truth.T_R_S
    else:
        dq_true, T_true = np.asarray(cal.dq_true, float), np.asarray(cal.T_R_S_true, float)
    q_hat = np.asarray(placement.q, float)
    retarget_err = 0.0
    if not np.allclose(cal.T_R_S, placement.T_R_S, atol=1e-12):
        fk, jac = numpy_kinematics(model)
        q_hat, err = retarget(fk, jac, q_hat, placement.T_R_S, cal.T_R_S)
        retarget_err = float(err.max())
    qd_hat = np.gradient(q_hat, placement.t, axis=0) if len(placement.t) > 1 else np.zeros_like(q_hat)
    box_start = nominal_box_start(
        cfg.replay, placement.t, placement.q, placement.d, placement.T_R_S, cfg.task, cfg.robot
    )
    replay = cfg.replay
    adaptation = cfg.adaptation
    room = 0.0
    if adaptation.name != "none":  # room for a policy that holds the clock
        room = float(adaptation.extra_s)
        replay = replay.model_copy(update={"settle_s": replay.settle_s + room})
    w = None
    if reference is not None and reference.wrench_mean is not None:
        w = {
            "t": np.asarray(reference.t, float),
            "mean": np.asarray(reference.wrench_mean, float),
            "cov": None if reference.wrench_cov is None else np.asarray(reference.wrench_cov, float),
        }
    plan = ReplayPlan(
        task=cfg.task,
        robot=cfg.robot,
        replay=replay,
        controller=cfg.controller,
        plugin_dirs=list(cfg.plugin_dirs),
        T_W_S_true=T_W_R(cfg.task) @ T_true,
        dq_true=dq_true,
        dq_est=np.asarray(cal.dq, float),
        t=np.asarray(placement.t, float),
        q_hat=q_hat,
        qd_hat=qd_hat,
        d=np.asarray(placement.d, float),
        box_start=box_start,
        ft_sensor=cfg.ft_sensor,
        seed=int(seed),
        truth=truth,
        adaptation=adaptation,
        T_R_S_est=np.asarray(cal.T_R_S, float),
        demo_wrench=w,
        adapt_room_s=room,
        demo_pose=None
        if reference is None
        else {
            "t": np.asarray(reference.t, float),
            "R": np.asarray(reference.R, float),
            "cov": np.asarray(reference.cov, float),
        },
    )
    return plan, retarget_err


def _held(rows: np.ndarray, n: int) -> np.ndarray:
    """rows (L, ...) to (n, ...) by repeating the last row (a trial that ended before the longest)."""
    return rows if len(rows) == n else np.concatenate([rows, np.repeat(rows[-1:], n - len(rows), axis=0)])


def collect(results) -> Replay:
    """The trials batched on the longest trial's clock (an adapted trial that ended earlier holds its last
    sample; its adaptation log runs on as the runner does outside the policy's window: full rate, offset kept)."""
    longest = max(results, key=lambda r: len(r.t))
    L = len(longest.t)
    a = [r.adaptation for r in results]
    adapt = {}
    if all(x is not None for x in a) and a:
        t_a = max((x["t"] for x in a), key=len)
        adapt = {
            "adapt_t": t_a,
            "adapt_tau": np.stack(
                [
                    np.r_[x["tau"], x["tau"][-1] + (t_a[len(x["t"]) :] - x["t"][-1])]
                    if len(x["t"]) < len(t_a)
                    else x["tau"]
                    for x in a
                ]
            ),
            "adapt_offset": np.stack([_held(x["offset"], len(t_a)) for x in a]),
        }
    return Replay(
        t=longest.t,
        q=np.stack([_held(r.q, L) for r in results]),
        tau=np.stack([_held(r.tau, L) for r in results]),
        wrench=np.stack([_held(r.wrench, L) for r in results]),
        box_pose=np.stack([_held(r.box_pose, L) for r in results]),
        displacement=np.stack([r.displacement for r in results]),
        success=np.array([r.success for r in results]),
        interventions=np.array([r.interventions for r in results], dtype=np.int64),
        penetration_mm=np.array([r.penetration_mm for r in results]),
        t_end=np.array([r.t[-1] for r in results]) if adapt else None,
        **adapt,
    )


def success_vs_displacement(disp: np.ndarray, success: np.ndarray, n_bins: int = 4) -> list[dict]:
    """Success rate in bins of the position displacement |(dx, dy)| (quantile bins)."""
    r = np.hypot(disp[:, 0], disp[:, 1]) * 1e3
    if len(r) == 0:
        return []
    edges = np.unique(np.quantile(r, np.linspace(0, 1, n_bins + 1)))
    out = []
    for i in range(len(edges) - 1):
        m = (r >= edges[i]) & ((r <= edges[i + 1]) if i == len(edges) - 2 else (r < edges[i + 1]))
        out.append(
            {
                "pos_mm_from": float(edges[i]),
                "pos_mm_to": float(edges[i + 1]),
                "n": int(m.sum()),
                "successes": int(success[m].sum()),
            }
        )
    return out


def controller_log_summary(logs: list, success: np.ndarray) -> dict | None:
    """Over the trials, the controller's own log (variable_impedance: the energy tank), None when it keeps none."""
    if not logs or any(x is None for x in logs):
        return None
    keys = [k for k, v in logs[0].items() if isinstance(v, (int, float))]
    out = {k: {"min": float(min(x[k] for x in logs)), "max": float(max(x[k] for x in logs))} for k in keys}
    if "tank_min_J" in logs[0]:  # a tank at its floor refused what the stiffness schedule asked
        low = [x["tank_min_J"] for x, s in zip(logs, success) if s]
        out["seated_trials_tank_min_J"] = float(min(low)) if low else None
    return out


def adaptation_trial_summary(log: dict) -> dict:
    """One trial's online adaptation in the summary: its events, the largest and the final correction,
    how long the reference's clock was held back."""
    off = np.asarray(log["offset"], float).reshape(-1, 6)
    mm = np.linalg.norm(off[:, :3], axis=1) * 1e3
    deg = np.rad2deg(np.linalg.norm(off[:, 3:], axis=1))
    lag = float(log["t"][-1] - log["tau"][-1]) if len(log["t"]) else 0.0
    return {
        "policy": log["policy"],
        "calls": int(len(log["t"])),
        "corrections": int(np.count_nonzero(np.any(np.diff(off, axis=0) != 0, axis=1))) if len(off) > 1 else 0,
        "offset_mm_max": float(mm.max()) if len(mm) else 0.0,
        "offset_deg_max": float(deg.max()) if len(deg) else 0.0,
        "final_offset_mm": (off[-1, :3] * 1e3).round(3).tolist() if len(off) else [0.0, 0.0, 0.0],
        "clock_held_s": round(lag, 4),
        "final_state": log["state"][-1] if log["state"] else None,
        "events": log["events"],
    }


def summarize(
    results,
    rep: Replay,
    reference,
    wall_total: float,
    cal_summary: dict,
    extra: dict,
    crit=None,
    t_release: float | None = None,
) -> tuple[dict, dict]:
    """The replay's summary section and the haptic mismatch; with the success criteria ``crit``, each
    trial's insertion metrics too (``lfd.analysis.insertion``; ``t_release``: the reference's release)."""
    n = len(results)
    k = int(rep.success.sum())
    hm = None
    if reference is not None and reference.wrench_mean is not None:
        hm = haptic_mismatch(reference.t, reference.wrench_mean, rep.t, rep.wrench, rep.success)
    peak_tz = np.max(np.abs(rep.wrench[..., 5]), axis=1)
    ins_trials, insertion = [{}] * n, None
    if crit is not None:
        has_w = reference is not None and reference.wrench_mean is not None
        ins_trials, insertion = insertion_metrics(
            rep.t,
            rep.box_pose,
            rep.wrench,
            rep.success,
            rep.interventions,
            crit,
            t_release,
            reference.t if has_w else None,
            reference.wrench_mean if has_w else None,
        )
    trials = []
    for i, r in enumerate(results):
        d = {
            "displacement": {
                "dx_mm": float(r.displacement[0] * 1e3),
                "dy_mm": float(r.displacement[1] * 1e3),
                "dyaw_deg": float(np.rad2deg(r.displacement[2])),
            },
            "success": bool(r.success),
            "peak_tau_z_Nm": float(peak_tz[i]),
            "final": {kk: v for kk, v in r.checks.items() if kk != "success"},
            "interventions": int(r.interventions),
            "penetration_mm": float(r.penetration_mm),
            "grip_penetration_mm": float(r.grip_penetration_mm),
            "realtime_factor": float(r.sim_s / r.wall_s),
            "wall_s": float(r.wall_s),
            "sim_s": float(r.sim_s),
            "penetration_by_pair_mm": r.penetration_by_pair_mm,
            "landing_refined_s": float(r.landing_refined_s),
            # a finger on the receptacle: the F/T sensor then reads its push too, not only the box's
            "gripper_touched_receptacle": bool(r.contact_steps.get("gripper-receptacle", 0) > 0),
            **ins_trials[i],
        }
        if r.randomised:
            d["randomised"] = r.randomised
        if r.adaptation is not None:
            d["adaptation"] = adaptation_trial_summary(r.adaptation)
        if r.controller is not None:  # the controller's own log (variable_impedance: its energy tank)
            d["controller"] = r.controller
        if hm is not None:
            d["wrench_rmse"] = {"force_N": hm["rmse"][i, :3].tolist(), "torque_Nm": hm["rmse"][i, 3:].tolist()}
        trials.append(d)
    rtf = np.array([r.sim_s / r.wall_s for r in results])
    summary = {
        "n_trials": n,
        "successes": k,
        "success_rate": k / n,
        "ci95": list(wilson_interval(k, n)),
        "trials": trials,
        "success_vs_displacement": success_vs_displacement(rep.displacement, rep.success),
        "haptic_mismatch": None
        if hm is None
        else {
            "force_rmse_N": hm["force_rmse_N"],
            "torque_rmse_Nm": hm["torque_rmse_Nm"],
            "peak_tau_z_Nm_demo": hm["demo_peak_tau_z_Nm"],
            "peak_tau_z_Nm_success_mean": float(np.mean(peak_tz[rep.success])) if k else None,
            "peak_tau_z_Nm_failure_mean": float(np.mean(peak_tz[~rep.success])) if k < n else None,
            # 1: successes twist {R} harder than every failure; 0: the reverse; 0.5: no separation
            "auc_peak_tau_z": None if np.isnan(hm["auc_peak_tau_z"]) else hm["auc_peak_tau_z"],
        },
        "insertion": insertion,
        "filter_interventions": int(rep.interventions.sum()),
        "filter_interventions_per_trial": rep.interventions.tolist(),
        "controller_log": controller_log_summary([r.controller for r in results], rep.success),
        "tau_abs_max_Nm": np.max([r.tau_abs_max for r in results], axis=0).tolist(),
        "realtime_factor": float(np.mean(rtf)),
        "realtime_factor_min": float(np.min(rtf)),
        "wall_s": float(wall_total),
        "sim_s_per_trial": float(np.mean([r.sim_s for r in results])),
        "penetration_mm_max": float(rep.penetration_mm.max()),
        "grip_penetration_mm_max": float(max(r.grip_penetration_mm for r in results)),
        # deepest contact of each kind of pair, max over the trials (mm)
        "penetration_by_pair_mm": {
            lab: float(max(r.penetration_by_pair_mm.get(lab, 0.0) for r in results))
            for lab in results[0].penetration_by_pair_mm
        },
        "gripper_touched_receptacle_trials": int(sum(t["gripper_touched_receptacle"] for t in trials)),
        "calibration": cal_summary,
        **extra,
    }
    if hm is None:
        summary["haptic_mismatch_note"] = "reference has no wrench statistics (demos without F/T data)"
    return summary, (hm or {})


def ft_sensor_sides(cfg, sensor) -> dict:
    """The F/T sensor model of each side of the haptic comparison."""
    name = cfg.demos.name
    rep = {
        **describe(sensor),
        "processing": f"tare over the first tare_s, box average onto the log clock ({cfg.replay.log_rate_hz:g} Hz)",
    }
    if name == "synthetic":
        dem = {
            **describe(sensor),
            "processing": "tare over the first tare_s, C3D analog channels, box average onto "
            "the reference clock (regressor rate)",
        }
    else:
        dem = {
            "model": f"recorded by the lab's sensor (demos={name}); its processing: the reader's tare, box average "
            "onto the reference clock"
        }
    return {"demos": dem, "replay": rep, "same_model": name == "synthetic"}


def physics_summary(plan) -> dict:
    """The contact and joint model the trials ran with."""
    r, rb = plan.replay, plan.robot
    dt = r.timestep / r.physics_substeps
    return {
        "control_period_s": r.timestep,
        "timestep_s": dt,
        "integrator": "implicitfast",
        "cone": "elliptic",
        "impratio": r.impratio,
        "solver": "Newton",
        "solref": list(SOLREF),
        "solimp": list(SOLIMP[:3]),
        "condim": CONDIM,
        "arm_collision": "capsules from the URDF collision cylinders vs table, receptacle, box",
        "joint_armature_kgm2": rb.armature,
        "joint_damping_Nms": rb.damping,
        "joint_frictionloss_Nm": list(rb.frictionloss),
        "finger_speed_m_s": r.finger_speed,
        "randomise": r.randomise.model_dump(),
        # after the release, while the box moves: the step / landing_refine (the contacts unchanged)
        "landing_refine": r.landing_refine if r.engine == "python" else 1,
        "landing_speed_m_s": r.landing_speed,
    }


def displacement_summary(dcfg, spread) -> dict:
    """The displacement the trials were drawn with: its distribution and its 1-sigma (or half-width) scale."""
    mm, deg = displacement_sigma(dcfg, spread)
    out = {
        "distribution": dcfg.distribution,
        "pos_mm": float(mm),
        "yaw_deg": float(deg),
        "scale_is": "+- half-width" if dcfg.distribution in ("uniform", "sweep") else "1 sigma",
    }
    if spread is not None:
        out["demonstrated"] = {
            "box_offset_mm": 1e3 * spread.sigma_m,
            "box_deg": spread.sigma_deg,
            "box_spread_mm": 1e3 * spread.spread_m,
            "box_spread_deg": spread.spread_deg,
        }
    return out


def box_nominal_summary(cfg, plan) -> dict:
    """Where the undisplaced box started (replay.box_nominal)."""
    start = plan.box_start if plan.box_start is not None else cfg.task.part_start
    return {
        "source": cfg.replay.box_nominal,
        "x_mm": float(start[0] * 1e3),
        "y_mm": float(start[1] * 1e3),
        "yaw_deg": float(np.rad2deg(start[2])),
    }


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
    dcfg = cfg.replay.displacement
    spread = demonstrated_spread(cfg.demos, cfg.task) if dcfg.distribution == "demonstrated" else None
    disp = sample_displacements(dcfg, cfg.replay.n_trials, ctx.rng("replay"), spread)
    t0 = time.perf_counter()
    if cfg.replay.situations.enabled or cfg.replay.perception == "mocap":
        return run_replay_situations(ctx, cfg, plan, placement, cal, reference, inputs, truth, disp, t0, spread)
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
        "box_nominal": box_nominal_summary(cfg, plan),
        "perception": observes(
            (reference.regressor if reference is not None else "") or cfg.regressor.name, "blind", None
        ),
        "displacement": displacement_summary(dcfg, spread),
    }
    extra["ft_sensor"] = ft_sensor_sides(cfg, plan.ft_sensor)
    extra["physics"] = physics_summary(plan)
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
    ctx, cfg, plan, placement, cal, reference, inputs, truth, disp, t0, spread=None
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
        "ft_sensor": ft_sensor_sides(cfg, plan.ft_sensor),
        "perception": sit["perception"],
        "box_nominal": box_nominal_summary(cfg, plan),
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
