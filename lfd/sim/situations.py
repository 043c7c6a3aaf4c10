"""Replay trials in new situations (section ``replay.situations``): the held part elsewhere, the fixed part moved.

Per trial a :class:`lfd.world.situations.Situation` is drawn: the held part's start moved by ``held_mm`` in a
random direction and turned by +-``held_yaw_deg`` from its nominal start (in the nominal {R}), the
fixed part (the receptacle) moved by ``fixed_mm`` on the table and turned by +-``fixed_yaw_deg`` (in {W}).
Everything in lfd is expressed in {R}, and the scene's receptacle stays where the task has it: a moved
receptacle is the robot base and the table-fixed box moved rigidly by the inverse move relative to
{R} (the same physics; the simulated robot stands at T_R_S_true' = M^-1 T_R_S_true, M = the move).

The mocap sees the frames at rest: the box and receptacle markers (``markers`` section) for
``observe_s`` with white noise (the demonstrations' ``marker_noise``), one rigid fit each over all
observations (:func:`lfd.mocap.frames.fit_static`, what the filter does for the demonstrations'
{B0}). The box it sees is the situation's own start: the trial's displacement (``replay.displacement``)
is a perturbation the robot does not know of, unless ``observe_displacement`` (then it sees the box
where it lies). The controller then knows the observed {B0} in the observed {R} and its base in it (the
calibrated base moved by the observed receptacle move). For those frames:

- the reference: ``tpgmm`` regenerates it from the stored ``gmm`` (:class:`Regenerator`); ``regressor=oracle``
  (gmr's fit), and with ``replay.perception=mocap`` every other regressor, moves the reference rigidly by
  the observed box's offset from the box the nominal plan grasps (:func:`expected_box`) until the grasp
  and blends back into {R} over the first half of the carry (:func:`oracle_reference`); without
  perception any other regressor keeps its one reference in {R} (it does not use the held part);
- PMP re-solves at the (fixed, estimated) base, warm-started from the nominal solution's first
  posture, all trials in one batched solve (candidate i: trial i's base and reference); a solution
  off the reference (the placement's ``err_pos_max_mm`` / ``err_rot_max_deg`` after the
  transient) or clamped at a joint limit makes the trial **infeasible**: reported apart,
  not run, not a failure of the skill.

Each feasible trial runs with its own plan (q_hat, d, box start, base) and the trial index's own
sensor noise stream, so a trial is the same whichever others run beside it.

``replay.perception=mocap`` without situations is this machinery with zero moves and the
displacement observed (:func:`perceiving`): the plain replay with the box's pose seen at each trial's start.

The situations are drawn and observed in :mod:`lfd.sim.situation_frames`, the references built in
:mod:`lfd.sim.situation_references`; this module runs the trials.
"""

from __future__ import annotations

import dataclasses
import multiprocessing as mp
import os
import time
from types import SimpleNamespace

import numpy as np

from lfd.errors import ConfigError, InputError
from lfd.geometry import se3_inv, so3_log
from lfd.sim import pool
from lfd.sim.accuracy import release_errors
from lfd.sim.config import Situations
from lfd.sim.situation_frames import draw_situations, frames_for
from lfd.sim.situation_references import Regenerator, Resolver, expected_box, reference_for
from lfd.sim.true_arm import TrueArm
from lfd.world.scene import T_W_R
from lfd.world.situations import Situation


def perceiving(sc: Situations) -> Situations:
    """The situations section of the plain replay with ``replay.perception=mocap``: no moves, the box and the
    receptacle seen at rest by the mocap (``sc``'s observation settings: ``observe=false`` gives the true
    frames instead), the trial's displacement included."""
    return sc.model_copy(
        update={
            "enabled": True,
            "held_mm": 0.0,
            "held_yaw_deg": 0.0,
            "fixed_mm": 0.0,
            "fixed_yaw_deg": 0.0,
            "observe_displacement": True,
        }
    )


def follows_box(regressor: str, perception: str) -> str | None:
    """How a regressor's reference uses the observed box: 'regenerated' (tpgmm), 'moved' (oracle; any with
    perception=mocap), None (it does not use the held part)."""
    if regressor == "tpgmm":
        return "regenerated"
    return "moved" if regressor == "oracle" or perception == "mocap" else None


def observes(regressor: str, perception: str, sc: Situations | None) -> dict:
    """What the robot perceived in a replay and what the reference did with it (the summary's ``perception``).
    ``sc``: the situations section the replay ran with (None: the plain, blind replay)."""
    if sc is None or not sc.enabled:
        ref = (
            "regenerated for the task's nominal {B0} (task.part_start), not observed"
            if regressor == "tpgmm"
            else "the plan as fitted, in {R}"
        )
        return {
            "mode": perception,
            "situated": False,
            "held": "not observed",
            "displacement_observed": False,
            "fixed": "not observed (the calibrated base)",
            "reference": ref,
            "label": "blind",
        }
    how = "mocap at rest (markers with noise, one rigid fit)" if sc.observe else "the true frame (observe=false)"
    f = follows_box(regressor, perception)
    ref = {
        "regenerated": "tpgmm regenerated for the observed {B0} and {R}",
        "moved": "moved rigidly by the observed held part's offset from where the plan grasps it, until the grasp",
        None: "fixed in {R} (does not use the held part); re-solved at the observed base",
    }[f]
    moved = bool(sc.held_mm or sc.held_yaw_deg or sc.fixed_mm or sc.fixed_yaw_deg)
    seen = "held part + displacement" if sc.observe_displacement else "held part, not the displacement"
    return {
        "mode": perception,
        "situated": moved,
        "held": how,
        "displacement_observed": bool(sc.observe_displacement),
        "fixed": how,
        "reference": ref,
        "label": f"{seen}; {'uses it' if f else 'does not use the held part'}",
    }  # a table's cell


def _run_job(args):
    plan, i, disp = args
    pool.init_worker(plan)
    return pool._run_one((i, disp))


def run_plans(plans: list, indices: list[int], disps: np.ndarray, workers: int, progress=None) -> list:
    """One trial per plan (trial index i: its own noise stream), in parallel processes like lfd.sim.pool."""
    jobs = [(p, int(i), np.asarray(d, float)) for p, i, d in zip(plans, indices, disps)]
    wrap = progress or (lambda it, **kw: it)
    outer = mp.get_start_method(allow_none=True)
    foreign = outer not in (None, "fork", "spawn", "forkserver")
    w = workers or (1 if foreign else (os.cpu_count() or 1))
    w = min(len(jobs), w)
    if w <= 1:
        return [_run_job(j) for j in wrap(jobs, total=len(jobs))]
    if foreign:
        mp.set_start_method("spawn", force=True)
    try:
        with mp.get_context("spawn").Pool(w) as p:
            out = list(wrap(p.imap(_run_job, jobs), total=len(jobs)))
    finally:
        if foreign:
            mp.set_start_method(outer, force=True)
    return sorted(out, key=lambda r: r.index)


def within_spread(cfg, sit: Situation) -> bool | None:
    """The situation inside the demonstrations' spread (task.held_spread / fixed_spread, per axis);
    None when the demonstrations say nothing about their spread."""
    if cfg.demos.name != "synthetic":
        return None
    bs, rs = cfg.task.held_spread, cfg.task.fixed_spread
    tol = 1e-9
    b, r = np.asarray(sit.held), np.asarray(sit.fixed)
    return bool(
        np.all(np.abs(b[:2]) <= bs[0] + tol)
        and abs(np.degrees(b[2])) <= bs[1] + tol
        and np.all(np.abs(r[:2]) <= rs[0] + tol)
        and abs(np.degrees(r[2])) <= rs[1] + tol
    )


def check(cfg, reference, sc: Situations, follow: str | None) -> None:
    what = "replay.situations.enabled=true" if cfg.replay.situations.enabled else "replay.perception=mocap"
    if cfg.replay.engine != "python":
        raise ConfigError(
            f"config error: {what} with replay.engine={cfg.replay.engine}: "
            "expected replay.engine=python (each trial runs its own plan)"
        )
    if sc.observe and follow is not None and not cfg.markers.box_names:
        raise ConfigError(
            f"config error: {what}: the box frame is observed by markers on the box; "
            "expected markers=box (or replay.situations.observe=false)"
        )


def run_situations(
    cfg,
    plan,
    placement,
    cal,
    reference,
    gmm,
    truth,
    disp: np.ndarray,
    rng: np.random.Generator,
    progress=None,
    sc: Situations | None = None,
):
    """Draw, observe, regenerate, re-solve and run every trial. Returns (results of the feasible trials,
    the summary section ``situations``); ``sc``: the situations section (None: cfg.replay.situations)."""
    sc = sc or cfg.replay.situations
    follow = follows_box(reference.regressor, cfg.replay.perception)
    check(cfg, reference, sc, follow)
    n = len(disp)
    sits = draw_situations(sc, n, rng)
    cal_T = np.asarray(cal.T_R_S, float)
    nominal = np.asarray(cfg.task.part_start if plan.box_start is None else plan.box_start, float)
    expected_B0 = expected_box(cfg, placement, nominal)
    resolve = Resolver(cfg, np.asarray(placement.q, float)[0])
    if reference.regressor == "tpgmm" and gmm is None:
        raise InputError(
            "replay: regressor=tpgmm in new situations needs the regressor stage's gmm artefact "
            "(inputs['regressor']['gmm'])"
        )
    regen = Regenerator(gmm, reference.t) if reference.regressor == "tpgmm" else None
    frames, refs, regen_s = [], [], []
    for i, sit in enumerate(sits):
        frames.append(frames_for(cfg, plan, cal_T, sit, disp[i], rng, sc))
        c0 = time.perf_counter()
        refs.append(reference_for(cfg, reference, regen, frames[-1], expected_B0, follow))
        regen_s.append(time.perf_counter() - c0)
    c0 = time.perf_counter()
    solved = resolve.many(refs, [ts.T_R_S_est for ts in frames]) if n else []
    resolve_s = time.perf_counter() - c0
    plans, idx, per, extra = [], [], [], []
    for i, (sit, ts, ref, (q, reason, err)) in enumerate(zip(sits, frames, refs, solved)):
        err.update(regenerate_s=round(regen_s[i], 4))
        e_obs = se3_inv(ts.B0_true) @ ts.B0_obs  # the mocap's error, plus the displacement when it is unobserved
        rec = {
            "trial": i,
            "held_mm": [float(1e3 * v) for v in sit.held[:2]],
            "held_yaw_deg": float(np.degrees(sit.held[2])),
            "fixed_mm": [float(1e3 * v) for v in sit.fixed[:2]],
            "fixed_yaw_deg": float(np.degrees(sit.fixed[2])),
            "within_demonstrated": within_spread(cfg, sit),
            "held_obs_err_mm": float(1e3 * np.linalg.norm(e_obs[:3, 3])),
            "held_obs_err_deg": float(np.degrees(np.linalg.norm(so3_log(e_obs[:3, :3])))),
            "feasible": reason == "ok",
            "reason": reason,
            **err,
        }
        per.append(rec)
        if reason != "ok":
            continue
        t = np.asarray(ref.t, float)
        qd = np.gradient(q, t, axis=0) if len(t) > 1 else np.zeros_like(q)
        T_WR0 = T_W_R(cfg.task)
        plans.append(
            dataclasses.replace(
                plan,
                T_W_S_true=T_WR0 @ ts.T_R_S_true,
                T_R_S_est=ts.T_R_S_est,
                t=t,
                q_hat=q,
                qd_hat=qd,
                d=np.asarray(ref.d, float),
                box_start=ts.box_start,
            )
        )
        idx.append(i)
        extra.append((ts, SimpleNamespace(t=t, q=q, T_R_S=ts.T_R_S_est)))
    results = run_plans(plans, idx, disp[idx], cfg.replay.workers, progress) if plans else []
    for r, p, (ts, planned) in zip(results, plans, extra):
        arm = TrueArm(dataclasses.replace(truth, T_R_S=ts.T_R_S_true), cfg.robot, cfg.task)
        acc = release_errors(p, planned, [r], arm)
        rec = per[r.index]
        rec["success"] = bool(r.success)
        if acc:
            rec.update({k: acc["trials"][0][k] for k in ("tool_grasp_mm", "in_hand_mm", "seat_mm")})
    feas = [p for p in per if p["feasible"]]
    k = sum(bool(p.get("success")) for p in feas)
    hands = [p["in_hand_mm"] for p in feas if "in_hand_mm" in p and p.get("success")]  # a missed box is not in hand
    inside = [p["within_demonstrated"] for p in per]
    summary = {
        **{kk: v for kk, v in sc.model_dump().items() if kk != "enabled"},
        "regressor": reference.regressor,
        "perception": observes(reference.regressor, cfg.replay.perception, sc),
        "n_drawn": n,
        "n_feasible": len(feas),
        "n_infeasible": n - len(feas),
        "infeasible_reasons": {r: sum(p["reason"] == r for p in per) for r in ("tracking", "limits")},
        "successes": k,
        "success_rate": (k / len(feas)) if feas else None,
        "within_demonstrated": inside[0] if inside and all(v == inside[0] for v in inside) else None,
        "in_hand_mm_mean_seated": float(np.mean(hands)) if hands else None,
        "held_obs_err_mm_mean": float(np.mean([p["held_obs_err_mm"] for p in per])) if per else None,
        "resolve_s": round(resolve_s, 3),
        "resolve_s_per_trial": round(resolve_s / n, 4) if n else None,
        "trials": per,
    }
    return results, summary
