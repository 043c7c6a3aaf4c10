"""What the replay stage makes of its trials: the ``Replay`` artefact (``collect``: the trials batched on
one clock) and the stage's summary (``summarize``: success with its interval, the haptic mismatch, each
trial's outcome, and the sections that say how the trials ran: physics, F/T sensors, displacement,
box start).
"""

from __future__ import annotations

import numpy as np

from lfd.analysis.haptics import haptic_mismatch, wilson_interval
from lfd.analysis.insertion import insertion_metrics
from lfd.sim.displacement import displacement_sigma
from lfd.types import Replay
from lfd.world.ft_sensor import describe
from lfd.world.scene import CONDIM, SOLIMP, SOLREF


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
            # a finger on the fixed part: the F/T sensor then reads its push too, not only the held part's
            "gripper_touched_fixed": bool(r.contact_steps.get("gripper-fixed", 0) > 0),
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
        "gripper_touched_fixed_trials": int(sum(t["gripper_touched_fixed"] for t in trials)),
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


def velocity_loop_summary(cfg, placement) -> dict:
    """The controller's damping on the encoders' velocity estimate along the plan (``lfd.control.velocity_loop``):
    its largest loop gain, where, and the rule (above it the torque-rate limit acts on many steps)."""
    from lfd.control import velocity_loop as vl
    from lfd.registry import build

    robot = build("robot", cfg.robot)
    q = np.asarray(placement.q, float)
    g, i, j = vl.loop_gain_along(cfg, robot, q, every=max(1, len(q) // 100))
    return {
        "loop_gain_max": g,
        "at_t_s": float(placement.t[i]) if i >= 0 else None,
        "joint": robot.joint_names[j] if j >= 0 else None,
        "bound_s": vl.settings(cfg, robot)[1],
        "rule_max": 1.0 / vl.GAIN_MARGIN,
    }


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
            "held_offset_mm": 1e3 * spread.sigma_m,
            "held_deg": spread.sigma_deg,
            "held_spread_mm": 1e3 * spread.spread_m,
            "held_spread_deg": spread.spread_deg,
        }
    return out


def held_nominal_summary(cfg, plan) -> dict:
    """Where the undisplaced held part started (replay.held_nominal)."""
    start = plan.box_start if plan.box_start is not None else cfg.task.part_start
    return {
        "source": cfg.replay.held_nominal,
        "x_mm": float(start[0] * 1e3),
        "y_mm": float(start[1] * 1e3),
        "yaw_deg": float(np.rad2deg(start[2])),
    }
