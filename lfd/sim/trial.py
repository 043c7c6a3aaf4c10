"""One replay trial: the robot follows q_hat(t) in MuJoCo under a 1 kHz Python control loop.

``ReplayPlan`` holds what a trial needs (picklable); :func:`run_trial` runs one displaced trial on a
compiled model; ``lfd.sim.pool`` runs many in parallel. mujoco is imported inside functions.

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
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from pydantic import BaseModel

from lfd import registry
from lfd.control.controllers import ControlReference, ControlState, needs_robot_gains, with_robot_gains
from lfd.control.estimation import VelocityEstimator
from lfd.control.safety import TorqueLimitFilter
from lfd.control.schedule import demo_schedule
from lfd.errors import LfdError
from lfd.geometry import interp_se3
from lfd.kinematics.robot import RobotModel
from lfd.sim.actuators import CommandDelay
from lfd.sim.config import ReplayConfig
from lfd.sim.contacts import PenetrationTracker, geom_classes
from lfd.sim.landing import LandingRefiner, landing_steps, release_step
from lfd.sim.own_model import OwnModel
from lfd.sim.robot import add_robot
from lfd.sim.sensing import box_pose_R, ft_columns, gripper_touches_box, sensed_wrench
from lfd.sim.success import seated_checks
from lfd.world import ft_sensor as FT
from lfd.world.scene import T_W_R, box_rest_z_R, build_scene, check_step


@dataclass
class ReplayPlan:
    """Everything a worker needs to run trials (picklable: plain configs and arrays)."""

    task: Any  # TaskConfig
    robot: Any  # RobotConfig
    replay: ReplayConfig
    controller: BaseModel  # the validated controller section (a dict is validated once, here); pickles typed
    plugin_dirs: list[str]
    T_W_S_true: np.ndarray  # (4,4) where the simulated robot's base really stands
    dq_true: np.ndarray  # (7,) the robot's real encoder offsets (q_true = q_measured + dq_true)
    dq_est: np.ndarray  # (7,) the controller's estimate (Calibration.dq)
    t: np.ndarray  # (T,) reference clock of q_hat, s
    q_hat: np.ndarray  # (T, 7) true-joint targets (retargeted to the estimated base)
    qd_hat: np.ndarray  # (T, 7)
    d: np.ndarray  # (T,) finger distance reference, m
    box_start: np.ndarray | None = None  # (3,) nominal box start [x, y, yaw] in {R}; None = task.part_start
    ft_sensor: Any = None  # FTSensorConfig (None = the section's defaults)
    seed: int = 0  # trial i draws sensor noise and physics randomisation from default_rng([seed, i])
    truth: Any = None  # RobotTruth: the simulated robot's errors (lfd.world.robot_error); None = the nominal robot
    # (encoder noise of trial i from default_rng([seed, i, 1]))
    adaptation: BaseModel | None = None  # the validated adaptation section (None / name 'none': nothing installed)
    T_R_S_est: np.ndarray | None = None  # (4,4) the base the controller believes in (calibration's estimate)
    demo_wrench: dict | None = None  # the demonstrations' wrench statistics: t (W,), mean (W, 6), cov (W, 6, 6)
    demo_pose: dict | None = None  # the regressor's reference: t (T,), R (T, 3, 3) R_R_G, cov (T, 7, 7) [p, r, d]
    adapt_room_s: float = 0.0  # the part of replay.settle_s that is an adaptation's room for a held clock (extra_s):
    # an adapted trial ends once its clock has run through the plain trial, so it runs only the room it used

    def __setattr__(self, name, value):
        # the sections cross into the workers typed (lfd.registry pickles them by kind and name): a dict is
        # validated here, once, never again in a worker; the robot's nominal gains where the controller
        # leaves them null, per-joint lists checked against the robot (``robot`` is set before ``controller``)
        if name == "controller" and (isinstance(value, dict) or needs_robot_gains(value)):
            raw = value if isinstance(value, dict) else value.model_dump()
            value = registry.validate_section("controller", with_robot_gains(raw, RobotModel(self.robot)))
        elif name == "adaptation" and isinstance(value, dict):
            value = registry.validate_section("adaptation", value)
        object.__setattr__(self, name, value)

    @property
    def n_steps(self) -> int:
        r = self.replay
        return int(round((self.t[-1] - self.t[0] + r.start_s + r.settle_s) / r.timestep))


@dataclass
class TrialResult:
    index: int
    displacement: np.ndarray  # (3,) dx, dy, dyaw
    t: np.ndarray  # (L,) log clock (reference time)
    q: np.ndarray  # (L, 7) true joint angles
    tau: np.ndarray  # (L, 7) commanded torque after the filter
    wrench: np.ndarray  # (L, 6) on {R} in {R}
    box_pose: np.ndarray  # (L, 7) {B} in {R}: x y z qw qx qy qz
    success: bool
    checks: dict
    interventions: int
    filter: dict
    penetration_mm: float  # deepest box-receptacle contact
    grip_penetration_mm: float  # deepest pad-box contact (the squeeze)
    wall_s: float
    sim_s: float
    tau_abs_max: np.ndarray = field(default_factory=lambda: np.zeros(7))  # over every control step
    penetration_by_pair_mm: dict = field(default_factory=dict)  # deepest penetration per pair type (lfd.sim.contacts)
    randomised: dict = field(default_factory=dict)  # the trial's physics draws (scale factors)
    adaptation: dict | None = None  # the online policy's log (lfd.sim.adapter.Adapter.record)
    landing_refined_s: float = 0.0  # trial time run at the finer landing step (lfd.sim.landing)
    contact_steps: dict = field(default_factory=dict)  # physics steps with a contact, per pair type (lfd.sim.contacts)
    controller: dict | None = (
        None  # the controller's own log of the trial (``record()``, e.g. variable_impedance's tank)
    )


def build_spec(plan: ReplayPlan):
    """MjSpec of the scene + robot at its true base (an engine may add actuators and sensors before compiling)."""
    spec = build_scene(plan.task)
    add_robot(spec, plan.task, plan.T_W_S_true, plan.robot, truth=plan.truth)
    if plan.truth is not None and plan.truth.payload_scale != 1.0:  # the box is not what the controller believes
        box = spec.body("box")
        box.mass = box.mass * plan.truth.payload_scale
        box.inertia = list(np.asarray(box.inertia, float) * plan.truth.payload_scale)
    spec.option.timestep = plan.replay.timestep / plan.replay.physics_substeps
    spec.option.impratio = plan.replay.impratio
    return spec


def compile_replay(spec):
    """Compile a replay spec: the scene's contacts as they are (one contact world with the demonstrations),
    refused in one line if the physics step would soften them."""
    check_step(spec.option.timestep, "replay.timestep / replay.physics_substeps")
    return spec.compile()


def build_model(plan: ReplayPlan):
    """Compiled scene + robot at its true base."""
    return compile_replay(build_spec(plan))


def own_model(plan: ReplayPlan) -> OwnModel:
    """The controller's own model for a plan: nominal robot and gripper, gravity from the base it believes in."""
    # only the base's tilt matters (gravity in {S}); without an estimate it is upright, as placements are
    R_W_S = T_W_R(plan.task)[:3, :3] @ np.asarray(plan.T_R_S_est, float)[:3, :3] if plan.T_R_S_est is not None else None
    return OwnModel(plan.robot, plan.task, R_W_S)


def control_reference(plan: ReplayPlan, needs_tool: bool, robot_model=None, needs_demo: bool = False):
    """Targets on the control clock: q_t = q_hat - dq_est (measured-joint targets), qd_t, T_S_E; with
    ``needs_demo`` the demonstrations' statistics too (``lfd.control.schedule.demo_schedule``)."""
    r = plan.replay
    n = plan.n_steps
    t_ctrl = plan.t[0] - r.start_s + np.arange(n) * r.timestep
    q = np.stack([np.interp(t_ctrl, plan.t, plan.q_hat[:, j]) for j in range(plan.q_hat.shape[1])], 1)
    qd = np.stack([np.interp(t_ctrl, plan.t, plan.qd_hat[:, j]) for j in range(plan.q_hat.shape[1])], 1)
    inside = (t_ctrl >= plan.t[0]) & (t_ctrl <= plan.t[-1])
    qd[~inside] = 0.0
    T_S_E = None
    if needs_tool or needs_demo:
        model = robot_model or RobotModel(plan.robot)
        T_S_E = interp_se3(t_ctrl, plan.t, model.fk(plan.q_hat).detach().numpy())
    demo = None
    if needs_demo:
        if plan.demo_pose is None:
            raise LfdError(
                f"controller={plan.controller.get('name')}: needs the regressor's reference (its "
                "covariance) in the replay plan; expected the replay stage to run after the regressor"
            )
        T_S_R = np.linalg.inv(
            np.asarray(
                plan.T_R_S_est if plan.T_R_S_est is not None else np.linalg.inv(T_W_R(plan.task)) @ plan.T_W_S_true,
                float,
            )
        )
        demo = demo_schedule(t_ctrl, plan.demo_pose, plan.demo_wrench, T_S_E, T_S_R)
    return t_ctrl, ControlReference(dt=r.timestep, q_t=q - plan.dq_est, qd_t=qd, T_S_E=T_S_E, demo=demo)


def contact_geoms(m) -> np.ndarray:
    """Geoms that take part in contacts (the ones the per-trial randomisation scales)."""
    return np.flatnonzero((m.geom_contype != 0) | (m.geom_conaffinity != 0))


def randomise_physics(m, base: tuple[np.ndarray, np.ndarray], cfg, rng: np.random.Generator) -> dict:
    """Scale the contact geoms' friction and contact time constant by log-normal factors (one per geom);
    ``base`` = (geom_friction, geom_solref) of the unrandomised model, restored first."""
    m.geom_friction[:] = base[0]
    m.geom_solref[:] = base[1]
    out = {}
    g = contact_geoms(m)
    if cfg.friction_rel > 0:
        f = np.exp(cfg.friction_rel * rng.standard_normal(len(g)))
        m.geom_friction[g, 0] *= f
        out["friction_scale_range"] = [float(f.min()), float(f.max())]
    if cfg.softness_rel > 0:
        f = np.exp(cfg.softness_rel * rng.standard_normal(len(g)))
        m.geom_solref[g, 0] = np.maximum(m.geom_solref[g, 0] * f, 2 * m.opt.timestep)  # MuJoCo's floor, made explicit
        out["softness_scale_range"] = [float(f.min()), float(f.max())]
    return out


def start_trial(m, d, plan: ReplayPlan, idx, disp, q0: np.ndarray, grip0: float):
    """Reset ``d`` to a trial's start: the box displaced by ``disp`` from its nominal start, the arm at the
    measured-joint target ``q0`` (true angles q0 + dq_true), the fingers at ``grip0``; mj_forward.
    Returns (box body id, set of the box's geoms)."""
    import mujoco

    task = plan.task
    mujoco.mj_resetData(m, d)
    T_WR = T_W_R(task)
    box_j = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, "box_free")
    box_b = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "box")
    box_geoms = {g for g in range(m.ngeom) if m.geom_bodyid[g] == box_b}
    bq = m.jnt_qposadr[box_j]
    bx, by, byaw = task.part_start if plan.box_start is None else plan.box_start
    p_R = np.array([bx + disp[0], by + disp[1], box_rest_z_R(task)])
    yaw = byaw + disp[2]
    d.qpos[bq : bq + 3] = T_WR[:3, :3] @ p_R + T_WR[:3, 3]
    d.qpos[bq + 3 : bq + 7] = [np.cos((yaw + task.yaw_W_R) / 2), 0, 0, np.sin((yaw + task.yaw_W_R) / 2)]
    d.qpos[idx.qpos] = q0 + plan.dq_true
    d.qpos[idx.finger_qpos] = grip0
    d.ctrl[idx.gripper_act] = grip0
    mujoco.mj_forward(m, d)
    return box_b, box_geoms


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

    ``own``: the controller's own model (:func:`own_model`); ``physics0``: (geom_friction, geom_solref) of the
    unrandomised model (needed when
    ``replay.randomise`` is on); ``classes``: geom classes for the penetration per pair type;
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
    wall0 = time.perf_counter()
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
    wall = time.perf_counter() - wall0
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
        penetration_mm=pen_pairs["box-receptacle"],
        grip_penetration_mm=pen_pairs["pad-box"],
        wall_s=wall,
        sim_s=n * r.timestep,
        tau_abs_max=tau_abs_max,
        penetration_by_pair_mm=pen_pairs,
        randomised=randomised,
        adaptation=None if adapter is None else adapter.record(),
        landing_refined_s=refine.refined_steps * r.timestep,
        contact_steps=track.touch_steps(),
        controller=ctrl.record() if hasattr(ctrl, "record") else None,
    )
