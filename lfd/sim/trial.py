"""One replay trial: the robot follows q_hat(t) in MuJoCo under a 1 kHz Python control loop.

:func:`run_trial` runs one displaced trial of a ``ReplayPlan`` (``lfd.sim.plan``) on a compiled model
(``lfd.sim.trial_setup``: the model, the targets, the start state); ``lfd.sim.pool`` runs many in
parallel. mujoco is imported inside functions.

What the controller reads (and nothing else of the simulation): the encoders (the true joint angle
minus the unknown offsets, plus the elastic deflection tau / k of the applied torque, noise,
quantised to the resolution: ``lfd.world.robot_error``), a velocity estimated from them
(``lfd.control.estimation``), the gripper's finger positions, and the F/T sensor (to an adaptation
policy). Its gravity, Coriolis and payload terms come from its own nominal model
(``lfd.sim.own_model``) at those readings. Its torque reaches the joints through the actuators'
delay and lag (``lfd.sim.actuators``).

The F/T signal: the physics' support reaction on the receptacle is logged at every physics step,
then passes through the F/T sensor model the demonstrations were recorded with
(``lfd.world.ft_sensor``: anti-aliasing filter, 1 kHz sampling, bias, drift, noise, quantisation,
tare) and is box-averaged onto the log clock, the processing the demonstrations' reference gets.
Trial ``i`` draws its sensor noise and its physics randomisation from ``default_rng([seed, i])``.
"""

from __future__ import annotations

import time

import numpy as np

from lfd.control.controllers import ControlReference, ControlState
from lfd.control.estimation import VelocityEstimator
from lfd.control.safety import TorqueLimitFilter
from lfd.kinematics.robot import RobotModel
from lfd.sim.actuators import CommandDelay
from lfd.sim.contacts import PenetrationTracker, geom_classes
from lfd.sim.landing import LandingRefiner, landing_steps, release_step
from lfd.sim.plan import TrialResult
from lfd.sim.sensing import box_pose_R, ft_columns, gripper_touches_box, sensed_wrench
from lfd.sim.success import seated_checks
from lfd.sim.trial_setup import randomise_physics, start_trial
from lfd.world import ft_sensor as FT
from lfd.world.scene import T_W_R


def run_trial(
    index,
    disp,
    *,
    plan,
    m,
    d,
    ctrl,
    idx,
    t_ctrl,
    ref,
    grip,
    held,
    own,
    on_frame=None,
    frame_every: int = 0,
    physics0=None,
    classes=None,
    adapt=None,
) -> TrialResult:
    """One closed-loop trial: 1 kHz Python control loop around mj_step1/mj_step2 (then
    ``replay.physics_substeps - 1`` more physics steps with the torque held).

    ``own``: the controller's own model (``lfd.sim.trial_setup.own_model``); ``physics0``: (geom_friction,
    geom_solref) of the unrandomised model (needed when ``replay.randomise`` is on); ``classes``: geom classes
    for the penetration per pair type;
    ``adapt``: ``adapt(t_ctrl, targets, rng)`` -> an online adaptation runner (``lfd.sim.adapter``) that
    rewrites the trial's own copy of the targets one period ahead (None: the targets as planned); it also
    says when the trial is done (``stop``: the clock has run through the plain trial and the policy's
    window is over), so the logs of an adapted trial may be shorter than ``t_ctrl``.
    """
    import mujoco

    r, task = plan.replay, plan.task
    rng = np.random.default_rng([int(plan.seed), int(index)])
    rz = r.randomise
    randomised = {}
    if rz.friction_rel > 0 or rz.softness_rel > 0:
        if physics0 is None:
            raise ValueError("run_trial: replay.randomise needs physics0 (the unrandomised friction and solref)")
        randomised = randomise_physics(m, physics0, rz, rng)
    sensor_cfg = plan.ft_sensor if plan.ft_sensor is not None else FT.FTSensorConfig()
    p = ctrl.params
    limits = np.asarray(p.effort_limits if p.effort_limits is not None else RobotModel(plan.robot).tau_max, float)
    filt = TorqueLimitFilter(limits, p.torque_rate_limit, r.timestep)
    adapter = None
    if adapt is not None:  # the trial's own targets, rewritten as the policy commands
        ref = ControlReference(
            dt=ref.dt,
            q_t=ref.q_t.copy(),
            qd_t=ref.qd_t.copy(),
            T_S_E=None if ref.T_S_E is None else ref.T_S_E.copy(),
            demo=ref.demo,
        )
        targets = {
            "q_t": ref.q_t,
            "qd_t": ref.qd_t,
            "grip": np.array(grip, float),
            "held": np.array(held, float),
            "T_S_E": ref.T_S_E,
        }
        adapter = adapt(t_ctrl, targets, rng)
        grip, held = targets["grip"], targets["held"]
    ctrl.reset(ref)
    n = len(t_ctrl)
    log_every = max(1, int(round(1.0 / (r.log_rate_hz * r.timestep))))
    n_log = (n + log_every - 1) // log_every

    T_WR = T_W_R(task)
    box_b, box_geoms = start_trial(m, d, plan, idx, disp, ref.q_t[0], grip[0])
    qs, ms = idx.qpos, idx.motors
    nj = qs.stop - qs.start  # the arm's joints
    sensor = ft_columns(m)
    s_f = int(sensor[0])
    contiguous = bool(np.all(np.diff(sensor) == 1))

    truth = plan.truth
    qpos = d.qpos
    state = ControlState(nj, tool=own)
    dq_true, dq_est = plan.dq_true, plan.dq_est
    fingers = idx.finger_qpos
    # the encoders: motor side of an elastic joint (link angle + tau/k of the torque applied) + noise, quantised
    inv_k = None
    if truth is not None and np.any(np.isfinite(truth.stiffness)):
        inv_k = 1.0 / np.asarray(truth.stiffness, float)
    noise = None
    if truth is not None and truth.encoder_noise > 0:
        noise = np.random.default_rng([int(plan.seed), int(index), 1]).normal(0.0, truth.encoder_noise, (n, nj))
    quantised = truth is not None and truth.encoder_resolution > 0
    # the first command holds the arm where it stands: the own model's gravity at the first reading
    np.subtract(qpos[qs], dq_true, out=state.q)
    np.add(state.q, dq_est, out=own.q)
    tau0 = own.bias(np.zeros(nj), qpos[fingers], np.zeros(nj))
    filt.reset(tau0)
    sub = int(r.physics_substeps)
    delay = CommandDelay(nj, 0 if truth is None else int(round(truth.torque_delay_s / r.timestep)), tau0)
    if m.na:  # lagging motors (MuJoCo integrates the lag): they start applying tau0
        d.act[m.actuator_actadr[ms]] = tau0
    d.ctrl[ms] = tau0
    mujoco.mj_forward(m, d)  # the arm stands held by tau0: the first reading carries its deflection
    est = VelocityEstimator(nj, r.timestep, p.velocity_filter_hz)
    first = True
    L_q = np.zeros((n_log, nj))
    L_tau = np.zeros((n_log, nj))
    L_bp = np.zeros((n_log, 3))
    L_bR = np.zeros((n_log, 3, 3))
    L_raw = np.zeros((n * sub, 6))  # the support reaction on the receptacle at every physics step
    tau_abs_max = np.zeros(nj)
    track = PenetrationTracker(classes if classes is not None else geom_classes(m, idx.gripper_geoms))
    update_pen = track.update
    step1, step2, step = mujoco.mj_step1, mujoco.mj_step2, mujoco.mj_step
    ctrl_arr, sdata = d.ctrl, d.sensordata
    ga = idx.gripper_act
    # plain python floats in the loop (numpy scalars compare slower); payload weight 0 if disabled
    w_pay = 1.0 if p.payload_compensation else 0.0
    held_l = (np.asarray(held) * w_pay).tolist()
    grip_l = np.asarray(grip).tolist()
    every = adapter.c if adapter is not None else 0
    h_prev = 1.0
    u = d.actuator_force[ms]  # the torque the joints apply (a view: the last physics step's)
    refine = LandingRefiner(m, r, box_b, task, release_step(grip))
    stop = n  # the adapter ends an adapted trial early once it has used what it needs of the room
    wall0, cpu0 = time.perf_counter(), time.process_time()
    for k in range(n):
        if k == stop:
            break
        refine.update(k, d)
        step1(m, d)
        np.subtract(qpos[qs], dq_true, out=state.q)
        if inv_k is not None:
            state.q += u * inv_k
        if noise is not None:
            state.q += noise[k]
        if quantised:
            truth.quantise(state.q, out=state.q)
        if first:
            est.reset(state.q)
            first = False
        state.qd[:] = est(state.q)
        np.add(state.q, dq_est, out=own.q)
        own.bias(state.qd, qpos[fingers], state.bias)
        if every and k % every == 0:  # the policy commands the next period's targets
            k1 = min(n, k + every)
            if adapter.step(k, k1, state.q, L_raw[adapter.consumed : k * sub], targets):
                held_l[k:k1] = (targets["held"][k:k1] * w_pay).tolist()
                grip_l[k:k1] = targets["grip"][k:k1].tolist()
            adapter.consumed = k * sub
            stop = adapter.stop
        h = held_l[k]
        if h > 0.0:
            own.payload(h, state.tau_payload)
        elif h_prev > 0.0:
            state.tau_payload[:] = 0.0
        h_prev = h
        tau = filt(ctrl(k, state))
        delay.command(tau)
        ctrl_arr[ms] = delay.target  # held until the next control step (the motors' lag acts on it)
        ctrl_arr[ga] = grip_l[k]
        if refine.fine > 1:  # the released box moves: finer steps, each physics slot logs their mean
            landing_steps(m, d, refine.fine, L_raw[k * sub : (k + 1) * sub], sensor, update_pen)
        else:
            step2(m, d)
            L_raw[k * sub] = sdata[s_f : s_f + 6] if contiguous else sdata[sensor]
            update_pen(d)
            for j in range(1, sub):  # the command held until the next control step
                step(m, d)
                L_raw[k * sub + j] = sdata[s_f : s_f + 6] if contiguous else sdata[sensor]
                update_pen(d)
        if k % log_every == 0:
            j = k // log_every
            L_q[j] = qpos[qs]
            L_tau[j] = tau
            L_bp[j] = d.xpos[box_b]
            L_bR[j] = d.xmat[box_b].reshape(3, 3)
            np.maximum(tau_abs_max, np.abs(tau), out=tau_abs_max)
            if on_frame is not None and k % frame_every == 0:
                on_frame(d, k)
    wall, cpu = time.perf_counter() - wall0, time.process_time() - cpu0
    refine.restore()
    if stop < n:  # the periods run
        n, n_log = stop, (stop + log_every - 1) // log_every
        t_ctrl, L_raw, L_q, L_tau, L_bp, L_bR = (
            t_ctrl[:n],
            L_raw[: n * sub],
            L_q[:n_log],
            L_tau[:n_log],
            L_bp[:n_log],
            L_bR[:n_log],
        )
    t_log = t_ctrl[::log_every][:n_log]
    wrench = sensed_wrench(plan, t_ctrl, t_log, L_raw, sensor_cfg, rng)
    pen_pairs = track.max_mm()
    box_pose, p_RB, R_RB = box_pose_R(T_WR, L_bp, L_bR)
    checks = seated_checks(p_RB[-1], R_RB[-1], gripper_touches_box(d, idx, box_geoms), task)
    return TrialResult(
        index=index,
        displacement=np.asarray(disp, float),
        t=t_log,
        q=L_q,
        tau=L_tau,
        wrench=wrench,
        box_pose=box_pose,
        success=bool(checks["success"]),
        checks=checks,
        interventions=int(filt.interventions),
        filter=filt.summary(),
        penetration_mm=pen_pairs["held-fixed"],
        grip_penetration_mm=pen_pairs["pad-held"],
        wall_s=wall,
        cpu_s=cpu,
        sim_s=n * r.timestep,
        tau_abs_max=tau_abs_max,
        penetration_by_pair_mm=pen_pairs,
        randomised=randomised,
        adaptation=None if adapter is None else adapter.record(),
        landing_refined_s=refine.refined_steps * r.timestep,
        contact_steps=track.touch_steps(),
        controller=ctrl.record() if hasattr(ctrl, "record") else None,
    )
