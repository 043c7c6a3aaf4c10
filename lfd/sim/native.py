"""Replay engine ``native`` (``replay.engine=native``): the controller as MuJoCo actuators, the trials stepped in C.

The python engine (``lfd.sim.trial.run_trial``) runs the controller and the torque filter in a 1 kHz Python
loop around mj_step1/mj_step2. Here the joint impedance law (``controller=joint_impedance``) becomes part
of the model, and ``mujoco.batch.Batch.rollout`` steps a batch of trials on ``replay.workers`` threads
(one MjData per trial: the solver's warm start carries over from chunk to chunk; the one-shot
``mujoco.rollout`` takes a warm start but does not hand the last one back). Python touches the trials
once every ``replay.chunk_s`` (a *chunk*): it hands over the chunk's targets, reads back what the chunk
recorded, and calls the chunk hook.

What is native, per arm joint j (q true angle, q_m = q - dq_true the encoder's view):

- the law: a general actuator with force ``K_j (ctrl - q) - D_j qd``, ctrl = the true-joint target
  q_t + dq_true (+ D_j / K_j qd_t with ``velocity_feedforward``) = ``K (q_t - q_m) - D (qd - ff qd_t)``;
- gravity compensation: ``gravcomp`` on every robot body, applied through the arm joints' actuators
  (``actuatorgravcomp``), as the python law's bias term;
- payload compensation: a site actuator at the tool pushing up along world z with ctrl = h m g, whose
  joint torques are the python law's J_z^T h m g;
- the torque limits: the joints' actuator force range (``actuatorfrcrange``) clamps the sum of the three,
  as the filter's final clip does.

Not reproduced (the agreement tests bound the effect on the trials):

- the torque-rate limit (``controller.torque_rate_limit``): not applied; ``filter["rate_exceeded_per_joint"]``
  counts the physics steps on which the applied torque changed faster than it allows (zero on the default
  trials);
- the zero-order hold: the law acts at every physics step (``replay.physics_substeps`` per control period)
  where the python engine holds each period's torque; the targets are held over the period as there;
- the Coriolis and centrifugal part of the python law's bias term (gravcomp cancels gravity only);
- the damping term is integrated implicitly (implicitfast includes actuator velocity terms); the python
  engine applies it explicitly from the step's velocity;
- the fingers' own weight along their slides is compensated too (passive gravcomp on the finger joints);
- the non-finite-command guard (no Python law runs, so none can arise).

Logged as in the python engine: q, the applied torque (the joints' actuator force: law + gravity + payload,
after the clamp), the box pose at ``log_rate_hz``; the support reaction on the receptacle at every physics
step (sensordata), then the same F/T sensor model; the deepest penetration per pair type from MuJoCo contact
sensors (the least contact distance of each pair of bodies, every step). A trial's ``wall_s`` is its share
of the batch's threads (batch wall time x threads / trials).

The chunk hook ``on_chunk(chunk: Chunk)`` is called before every chunk with the batch's state and the
previous chunk's raw wrench; it may rewrite the chunk's targets in place (where an online adaptation
policy plugs in).

The model (actuators, contact sensors) and the checks of what can run natively: :mod:`lfd.sim.native_model`.
"""

from __future__ import annotations

import copy
import time
from dataclasses import dataclass

import numpy as np

from lfd import registry
from lfd.errors import LfdError
from lfd.sim.adapter import Adapter, adaptation_active, plan_context
from lfd.sim.contacts import LABELS
from lfd.sim.gripper_command import gripper_schedule
from lfd.sim.native_model import NativeModel, check_native, native_model
from lfd.sim.plan import ReplayPlan, TrialResult
from lfd.sim.sensing import box_pose_R, gripper_touches_box, sensed_wrench
from lfd.sim.success import seated_checks
from lfd.sim.trial_setup import control_reference, own_model, randomise_physics, start_trial
from lfd.world import ft_sensor as FT
from lfd.world.scene import GRAVITY, T_W_R

GROUP = 64  # trials stepped together (bounds the per-step wrench kept in memory)


@dataclass
class Chunk:
    """What the chunk hook sees before control periods k0..k1-1 of the trials ``trials`` (N of them)."""

    k0: int
    k1: int
    t: np.ndarray  # (c,) control clock of the chunk's periods (reference time), s
    trials: np.ndarray  # (N,) trial indices
    q: np.ndarray  # (N, 7) measured joint angles (encoders) now
    qd: np.ndarray  # (N, 7) joint velocities now
    wrench_raw: np.ndarray | None  # (N, c_prev * substeps, 6) support reaction on the receptacle, every physics
    # step of the previous chunk
    q_target: np.ndarray  # (N, c, 7) measured-joint targets of this chunk: writable
    grip: np.ndarray  # (N, c) finger commands of this chunk, m: writable


def chunk_steps(replay) -> int:
    """Control periods per chunk (``chunk_s`` rounded to whole periods, at least one)."""
    return max(1, int(round(replay.chunk_s / replay.timestep)))


def run_trials_native(
    plan: ReplayPlan, displacements: np.ndarray, threads: int, progress=None, on_chunk=None
) -> list[TrialResult]:
    """Every trial of ``displacements`` (n, 3) on the native engine, ``threads`` threads; results by index."""
    check_native(plan)
    ctrl = registry.build("controller", plan.controller)
    p = ctrl.params
    nm = native_model(plan, p)
    n_trials = len(displacements)
    wrap = progress or (lambda it, **kw: it)

    def results():
        for g0 in range(0, n_trials, GROUP):
            yield from _run_group(
                plan, p, nm, displacements, np.arange(g0, min(n_trials, g0 + GROUP)), threads, on_chunk
            )

    return list(wrap(results(), total=n_trials))


def _run_group(plan, p, nm: NativeModel, displacements, ids, threads, on_chunk):
    import mujoco
    from mujoco.batch import Batch

    r, task = plan.replay, plan.task
    m, idx = nm.m, nm.idx
    qs, vs, ms, ga = idx.qpos, idx.qvel, idx.motors, idx.gripper_act
    t_ctrl, ref = control_reference(plan, False)
    travel = float(m.jnt_range[m.actuator_trnid[ga, 0], 1])
    grip, held = gripper_schedule(plan, t_ctrl, idx.open_width, travel)
    n, G, c, sub = len(t_ctrl), len(ids), chunk_steps(r), int(r.physics_substeps)
    nq = qs.stop - qs.start  # the arm's joints
    K = np.asarray(p.stiffness, float)
    ff = (np.asarray(p.damping, float) / np.where(K > 0, K, 1.0)) if p.velocity_feedforward else np.zeros(nq)
    # the controls of every step, the same for every trial unless the hook rewrites them
    u0 = np.zeros((n, m.nu))
    u0[:, ms] = ref.q_t + plan.dq_true + ff * ref.qd_t
    u0[:, ga] = grip
    u0[:, nm.payload_act] = np.asarray(held) * (task.part_mass * GRAVITY if p.payload_compensation else 0.0)
    log_every = max(1, int(round(1.0 / (r.log_rate_hz * r.timestep))))
    n_log = (n + log_every - 1) // log_every
    sensor_cfg = plan.ft_sensor if plan.ft_sensor is not None else FT.FTSensorConfig()
    rz = r.randomise
    physics0 = (m.geom_friction.copy(), m.geom_solref.copy())

    ctx_adapt = plan_context(plan) if adaptation_active(plan) else None
    shadow = own_model(plan) if ctx_adapt is not None else None
    adapters, targets = [], []
    batch = Batch(m, nsim=G, nthread=threads, persistent=True)
    rngs, randomised, models = [], [], []
    d = mujoco.MjData(m)
    tau_prev = np.zeros((G, nq))
    box_b = box_geoms = None
    for j, i in enumerate(ids):
        rng = np.random.default_rng([int(plan.seed), int(i)])
        mi, rand = m, {}
        if rz.friction_rel > 0 or rz.softness_rel > 0:
            mi = copy.copy(m)
            rand = randomise_physics(mi, physics0, rz, rng)
        rngs.append(rng)
        if ctx_adapt is not None:  # each trial's own targets, rewritten one period ahead by its policy
            tg = {
                "q_t": ref.q_t.copy(),
                "qd_t": ref.qd_t.copy(),
                "grip": np.asarray(grip, float).copy(),
                "held": np.asarray(held, float).copy(),
                "T_S_E": None,
            }
            targets.append(tg)
            adapters.append(
                Adapter(
                    plan, ctx_adapt, t_ctrl, {k: (None if v is None else v.copy()) for k, v in tg.items()}, rng, shadow
                )
            )
        randomised.append(rand)
        models.append(mi)
        box_b, box_geoms = start_trial(mi, d, plan, idx, np.asarray(displacements[i], float), ref.q_t[0], grip[0])
        tau_prev[j] = np.clip(d.qfrc_bias[vs], -nm.limits, nm.limits)  # the python filter's start
        mujoco.mj_getState(mi, d, batch.state[j], mujoco.mjtState.mjSTATE_INTEGRATION)
    if any(mi is not m for mi in models):
        batch.set_models(models)

    L_q = np.zeros((G, n_log, nq))
    L_tau = np.zeros((G, n_log, nq))
    L_bp = np.zeros((G, n_log, 3))
    L_bR = np.zeros((G, n_log, 3, 3))
    L_raw = np.zeros((G, n * sub, 6))
    tau_abs_max = np.zeros((G, nq))
    clip = np.zeros((G, nq), np.int64)
    rate = np.zeros((G, nq), np.int64)
    clipped_steps = np.zeros(G, np.int64)
    step_max = p.torque_rate_limit * r.timestep / sub  # per physics step
    pen = np.zeros((G, len(nm.contact_cols)))
    near = nm.limits * (1.0 - 1e-9)
    cc = nm.contact_cols  # a slice where the sensors are contiguous (they are added in one block)
    if len(cc) and np.all(np.diff(cc) == 1):
        cc = slice(int(cc[0]), int(cc[-1]) + 1)
    record = ("sensordata", "qpos", "qfrc_actuator", "xpos", "xmat")
    bufs: dict[int, dict] = {}  # chunk length -> record arrays, reused from chunk to chunk
    wall = 0.0
    raw_prev = None
    if adapters:
        c = adapters[0].c  # the chunk is the policy's period
        w_pay = task.part_mass * GRAVITY if p.payload_compensation else 0.0
    ends: dict[int, tuple] = {}  # an adapted trial done before the batch: what it had at its end
    for k0 in range(0, n, c):
        if adapters:
            for j, a in enumerate(adapters):
                if a.stop <= k0 and j not in ends:
                    ends[j] = (
                        gripper_touches_box(batch.get_data(j), idx, box_geoms),
                        int(clipped_steps[j]),
                        clip[j].copy(),
                        rate[j].copy(),
                        pen[j].copy(),
                        tau_abs_max[j].copy(),
                    )
            if len(ends) == G:
                break
        k1 = min(n, k0 + c)
        u = np.empty((G, k1 - k0, m.nu))
        u[:] = u0[k0:k1]
        ns = (k1 - k0) * sub  # physics steps of the chunk
        if adapters:
            q_now = batch.bind("qpos")[:, qs] - plan.dq_true
            for j, (a, tg) in enumerate(zip(adapters, targets)):
                if j in ends:  # done: stepped on with the batch, nothing of it kept
                    continue
                a.step(k0, k1, q_now[j], raw_prev[j] if raw_prev is not None else np.zeros((0, 6)), tg)
                u[j][:, ms] = tg["q_t"][k0:k1] + plan.dq_true + ff * tg["qd_t"][k0:k1]
                u[j, :, ga] = tg["grip"][k0:k1]
                u[j, :, nm.payload_act] = tg["held"][k0:k1] * w_pay
        if on_chunk is not None:
            q_now = batch.bind("qpos")[:, qs] - plan.dq_true
            qd_now = batch.bind("qvel")[:, vs].copy()
            q_target = np.broadcast_to(ref.q_t[k0:k1], (G, k1 - k0, nq)).copy()
            on_chunk(
                Chunk(
                    k0=k0,
                    k1=k1,
                    t=t_ctrl[k0:k1],
                    trials=np.asarray(ids),
                    q=q_now,
                    qd=qd_now,
                    wrench_raw=raw_prev,
                    q_target=q_target,
                    grip=u[:, :, ga],
                )
            )
            u[:, :, ms] = q_target + plan.dq_true + ff * ref.qd_t[k0:k1]
        if sub > 1:  # the targets held over the control period's physics steps
            u = np.repeat(u, sub, axis=1)
        w0 = time.perf_counter()
        try:
            out = batch.rollout(ns, control=u, record=record, out=bufs.get(ns))
            bufs[ns] = out
        except RuntimeError as e:
            raise LfdError(f"replay.engine=native: MuJoCo failed in steps {k0}-{k1}: {e}") from None
        wall += time.perf_counter() - w0
        sd = out["sensordata"]
        raw_prev = L_raw[:, k0 * sub : k1 * sub]
        raw_prev[:] = sd[:, :, nm.ft_cols[0] : nm.ft_cols[0] + 6] if nm.ft_contiguous else sd[:, :, nm.ft_cols]
        if len(nm.contact_cols):
            np.maximum(pen, -sd[:, :, cc].min(axis=1), out=pen)
        tau = out["qfrc_actuator"][:, :, vs]
        np.maximum(tau_abs_max, np.abs(tau).max(axis=1), out=tau_abs_max)
        sat = (np.abs(tau) >= near).reshape(G, k1 - k0, sub, nq).any(axis=2)  # per control period
        clip += sat.sum(axis=1)
        clipped_steps += sat.any(axis=2).sum(axis=1)
        rate += np.abs(tau[:, 0] - tau_prev) > step_max + 1e-9
        rate += (np.abs(tau[:, 1:] - tau[:, :-1]) > step_max + 1e-9).sum(axis=1)
        tau_prev = tau[:, -1].copy()
        ks = np.arange(k0, k1)
        sel = ks % log_every == 0
        if sel.any():
            li = ks[sel] // log_every
            end = (ks[sel] - k0) * sub + sub - 1  # the control period's last physics step, as the python log
            L_q[:, li] = out["qpos"][:, end][:, :, qs]
            L_tau[:, li] = tau[:, end - sub + 1]  # the torque at the period's start (the python command)
            L_bp[:, li] = out["xpos"][:, end, box_b]
            L_bR[:, li] = out["xmat"][:, end, box_b].reshape(G, -1, 3, 3)

    T_WR = T_W_R(task)
    t_log = t_ctrl[::log_every][:n_log]
    labels = [np.flatnonzero(nm.contact_label == k) for k in range(len(LABELS))]
    zeros7 = [0] * nq
    for j, i in enumerate(ids):
        nj = adapters[j].stop if adapters else n  # the periods trial j ran (an adapted one may end early)
        lj = (nj + log_every - 1) // log_every
        wrench = sensed_wrench(plan, t_ctrl[:nj], t_log[:lj], L_raw[j, : nj * sub], sensor_cfg, rngs[j])
        box_pose, p_RB, R_RB = box_pose_R(T_WR, L_bp[j, :lj], L_bR[j, :lj])
        if j in ends:
            touches, clipped_steps[j], clip[j], rate[j], pen[j], tau_abs_max[j] = ends[j]
        else:
            touches = gripper_touches_box(batch.get_data(j), idx, box_geoms)
        checks = seated_checks(p_RB[-1], R_RB[-1], touches, task)
        pen_pairs = {
            lab: float(pen[j, labels[k]].max() * 1e3) + 0.0 if len(labels[k]) else 0.0  # + 0: no -0.0
            for k, lab in enumerate(LABELS)
        }
        filt = {
            "interventions": int(clipped_steps[j]),
            "steps": nj,
            "nonfinite_per_joint": zeros7,
            "rate_per_joint": zeros7,
            "clip_per_joint": clip[j].tolist(),
            "rate_exceeded_per_joint": rate[j].tolist(),
        }
        yield TrialResult(
            index=int(i),
            displacement=np.asarray(displacements[i], float),
            t=t_log[:lj],
            q=L_q[j, :lj],
            tau=L_tau[j, :lj],
            wrench=wrench,
            box_pose=box_pose,
            success=bool(checks["success"]),
            checks=checks,
            interventions=int(clipped_steps[j]),
            filter=filt,
            penetration_mm=pen_pairs["held-fixed"],
            grip_penetration_mm=pen_pairs["pad-held"],
            wall_s=wall * max(1, min(threads, G)) / G,
            sim_s=nj * r.timestep,
            tau_abs_max=tau_abs_max[j],
            penetration_by_pair_mm=pen_pairs,
            randomised=randomised[j],
            adaptation=adapters[j].record() if adapters else None,
            # the contact sensors keep the deepest contact, not a count: 1 = touched at least once
            contact_steps={lab: int(v > 0) for lab, v in pen_pairs.items()},
        )
