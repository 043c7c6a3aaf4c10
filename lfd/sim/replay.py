"""Section ``replay`` (ReplayConfig) and the trial runner: the robot follows q_hat(t) in MuJoCo.

See :func:`run_trials`. Imports of mujoco happen inside functions (this module registers a section).
"""
from __future__ import annotations

from typing import Literal

from pydantic import Field

from lfd.config import register_section
from lfd.plotting import pyplot, save_figure
from lfd.registry import Params


class Displacement(Params):
    """Per-trial displacement of the box's initial pose on the table (in {R})."""

    distribution: Literal["normal", "uniform"] = Field("normal", description="normal: sigma = the values below; uniform: +- the values below")
    pos_mm: float = Field(3.0, ge=0, description="x and y displacement scale, mm")
    yaw_deg: float = Field(5.0, ge=0, description="yaw displacement scale, deg")
    scale: float = Field(1.0, ge=0, description="multiplies pos_mm and yaw_deg (0 = no displacement; one sweep knob)")
    seed: int | None = Field(None, description="null = the run's seed (ctx.rng('replay'))")


class RobotError(Params):
    """The simulated robot's unknown errors, drawn once with their own seed (same robot in every run)."""

    joint_offset_sigma_deg: float = Field(0.5, ge=0, description="encoder offsets, 1 sigma per joint")
    base_pos_sigma_mm: float = Field(2.0, ge=0, description="base placement error, 1 sigma per axis")
    base_rot_sigma_deg: float = Field(0.2, ge=0, description="base orientation error, 1 sigma per axis")
    seed: int = Field(7, ge=0)


class SuccessCriteria(Params):
    """Box seated at the end: bottom-face centre near {R}'s origin, level, on the floor, released."""

    pos_tol_mm: float = Field(2.0, gt=0, description="|x|, |y| of {B} in {R}")
    height_tol_mm: float = Field(2.0, gt=0, description="|z| of {B} in {R}")
    tilt_tol_deg: float = Field(3.0, gt=0, description="angle between z_B and z_R")
    require_released: bool = Field(True, description="no gripper-box contact at the end")


class ReplayConfig(Params):
    n_trials: int = Field(30, ge=1)
    displacement: Displacement = Field(Displacement(), description="box start pose, per trial, in {R}")
    robot_error: RobotError = RobotError()
    success: SuccessCriteria = Field(SuccessCriteria(), description="box seated at the end")
    workers: int = Field(0, ge=0, description="parallel processes; 0 = all cores (1 inside a Hydra joblib job)")
    timestep: float = Field(0.001, gt=0, le=0.005, description="physics and control period, s")
    log_rate_hz: float = Field(100.0, gt=0, description="rate q, tau, wrench and box pose are logged at")
    settle_s: float = Field(1.0, ge=0, description="holding the last reference after the trajectory, s")
    start_s: float = Field(0.3, ge=0, description="holding the first reference before it starts, s")
    grasp_width_tol: float = Field(0.004, ge=0, description="d_ref below box width + this = grasping, m")
    grip_squeeze: float = Field(0.05, ge=0, description="finger target this much below d_ref while grasping (the default closes fully, squeezing with task.gripper.grip_force, as the demonstrator did), m")
    payload_ramp_s: float = Field(0.3, gt=0, description="payload compensation fades in/out over this time, s")
    impratio: float = Field(10.0, ge=1)
    render_frames: int = Field(0, ge=0, le=64, description="offscreen frames of trial 0 in one contact sheet "
                               "(0 = off; needs EGL or OSMesa: MUJOCO_GL=egl)")
    box_nominal: Literal["grasp", "task"] = Field("grasp", description="undisplaced box start: 'grasp' = under the planned grasp (where the "
                                         "demonstrations grasped it, from q_hat at the first closed d_ref), "
                                         "'task' = task.box_start")


register_section("replay", ReplayConfig)


# ---------------------------------------------------------------------------------------------
# the trial runner

import os  # noqa: E402
import time  # noqa: E402
from dataclasses import dataclass, field  # noqa: E402
from typing import Any  # noqa: E402

import numpy as np  # noqa: E402

GRAVITY = 9.81


@dataclass
class ReplayPlan:
    """Everything a worker needs to run trials (picklable: plain configs and arrays)."""

    task: Any  # TaskConfig
    robot: Any  # RobotConfig
    replay: ReplayConfig
    controller: dict  # the controller section, dumped (rebuilt through the registry in the worker)
    plugin_dirs: list[str]
    T_W_S_true: np.ndarray  # (4,4) where the simulated robot's base really stands
    dq_true: np.ndarray  # (7,) the robot's real encoder offsets (q_true = q_measured + dq_true)
    dq_est: np.ndarray  # (7,) the controller's estimate (Calibration.dq)
    t: np.ndarray  # (T,) reference clock of q_hat, s
    q_hat: np.ndarray  # (T, 7) true-joint targets (retargeted to the estimated base)
    qd_hat: np.ndarray  # (T, 7)
    d: np.ndarray  # (T,) finger distance reference, m
    box_start: np.ndarray | None = None  # (3,) nominal box start [x, y, yaw] in {R}; None = task.box_start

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
    penetration_mm: float  # deepest contact not involving the gripper (box in receptacle, on table)
    grip_penetration_mm: float  # deepest pad-box contact (the squeeze)
    wall_s: float
    sim_s: float
    tau_abs_max: np.ndarray = field(default_factory=lambda: np.zeros(7))  # over every control step


def build_model(plan: ReplayPlan):
    """Compiled scene + robot at its true base."""
    from lfd.sim.robot import add_robot
    from lfd.sim.scene import build_scene

    spec = build_scene(plan.task)
    add_robot(spec, plan.task, plan.T_W_S_true, plan.robot)
    spec.option.timestep = plan.replay.timestep
    spec.option.impratio = plan.replay.impratio
    return spec.compile()


class _ShadowKinematics:
    """The controller's own model (arm alone, base at the origin): tool pose and Jacobian in {S}."""

    def __init__(self, robot_cfg):
        import mujoco

        from lfd.sim.robot import robot_spec

        self.mj = mujoco
        self.m = robot_spec(robot_cfg).compile()
        self.d = mujoco.MjData(self.m)
        self.site = mujoco.mj_name2id(self.m, mujoco.mjtObj.mjOBJ_SITE, "tool")
        self.q = np.zeros(7)
        self.jac = np.zeros((6, self.m.nv))
        self.T = np.eye(4)

    def __call__(self):
        mj, m, d = self.mj, self.m, self.d
        d.qpos[:7] = self.q
        mj.mj_kinematics(m, d)
        mj.mj_comPos(m, d)
        mj.mj_jacSite(m, d, self.jac[:3], self.jac[3:], self.site)
        self.T[:3, :3] = d.site_xmat[self.site].reshape(3, 3)
        self.T[:3, 3] = d.site_xpos[self.site]
        return self.T, self.jac[:, :7]


def control_reference(plan: ReplayPlan, needs_tool: bool, robot_model=None):
    """Targets on the control clock: q_t = q_hat - dq_est (measured-joint targets), qd_t, T_S_E."""
    from lfd.control.controllers import ControlReference

    r = plan.replay
    n = plan.n_steps
    t_ctrl = plan.t[0] - r.start_s + np.arange(n) * r.timestep
    q = np.stack([np.interp(t_ctrl, plan.t, plan.q_hat[:, j]) for j in range(7)], 1)
    qd = np.stack([np.interp(t_ctrl, plan.t, plan.qd_hat[:, j]) for j in range(7)], 1)
    inside = (t_ctrl >= plan.t[0]) & (t_ctrl <= plan.t[-1])
    qd[~inside] = 0.0
    T_S_E = None
    if needs_tool:
        from lfd.geometry import interp_se3
        from lfd.kinematics.robot import Gen3Model

        model = robot_model or Gen3Model(plan.robot)
        T_S_E = interp_se3(t_ctrl, plan.t, model.fk(plan.q_hat).detach().numpy())
    return t_ctrl, ControlReference(dt=r.timestep, q_t=q - plan.dq_est, qd_t=qd, T_S_E=T_S_E)


def gripper_schedule(plan: ReplayPlan, t_ctrl: np.ndarray, open_width: float, travel: float):
    """(grip ctrl (n,), payload weight in [0, 1] (n,)) from the reference finger distance."""
    r, task = plan.replay, plan.task
    d = np.interp(t_ctrl, plan.t, plan.d)
    grasp = d < task.box_size + r.grasp_width_tol
    d_cmd = np.where(grasp, d - r.grip_squeeze, d)
    ctrl = np.clip((open_width - d_cmd) / 2, 0.0, travel)
    w = max(1, int(round(r.payload_ramp_s / r.timestep)))
    kernel = np.ones(w) / w
    held = np.convolve(np.pad(grasp.astype(float), (w - 1, 0), mode="edge"), kernel, mode="valid")
    return ctrl, held


_WORKER: dict = {}


def _init_worker(plan: ReplayPlan) -> None:
    import mujoco

    from lfd import registry

    registry.discover(plan.plugin_dirs)  # a spawned worker sees only what it imports
    from lfd.control import controllers  # noqa: F401  (registers the built-ins)
    from lfd.sim.robot import RobotIndex

    m = build_model(plan)
    ctrl = registry.build("controller", plan.controller)
    idx = RobotIndex.of(m, plan.task)
    t_ctrl, ref = control_reference(plan, ctrl.needs_tool)
    travel = float(m.jnt_range[m.actuator_trnid[idx.gripper_act, 0], 1])
    grip, held = gripper_schedule(plan, t_ctrl, idx.open_width, travel)
    _WORKER.update(plan=plan, m=m, d=mujoco.MjData(m), ctrl=ctrl, idx=idx, t_ctrl=t_ctrl, ref=ref,
                   grip=grip, held=held, shadow=_ShadowKinematics(plan.robot) if ctrl.needs_tool else None)


def _run_one(args) -> TrialResult:
    i, disp = args
    return run_trial(i, np.asarray(disp, float), **_WORKER)


def run_trial(index, disp, *, plan, m, d, ctrl, idx, t_ctrl, ref, grip, held, shadow, on_frame=None,
              frame_every: int = 0) -> TrialResult:
    """One closed-loop trial: 1 kHz Python control loop around mj_step1/mj_step2."""
    import mujoco

    from lfd.control.controllers import ControlState
    from lfd.control.safety import TorqueLimitFilter
    from lfd.geometry import matrix_to_quat, quat_to_matrix
    from lfd.kinematics.robot import Gen3Model
    from lfd.sim.scene import T_W_R, box_rest_z_R

    r, task = plan.replay, plan.task
    p = ctrl.params
    limits = np.asarray(p.effort_limits if p.effort_limits is not None else Gen3Model(plan.robot).tau_max, float)
    filt = TorqueLimitFilter(limits, p.torque_rate_limit, r.timestep)
    ctrl.reset(ref)
    n = len(t_ctrl)
    log_every = max(1, int(round(1.0 / (r.log_rate_hz * r.timestep))))
    n_log = (n + log_every - 1) // log_every

    mujoco.mj_resetData(m, d)
    T_WR = T_W_R(task)
    box_j = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, "box_free")
    box_b = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "box")
    box_geoms = {g for g in range(m.ngeom) if m.geom_bodyid[g] == box_b}
    bq = m.jnt_qposadr[box_j]
    bx, by, byaw = task.box_start if plan.box_start is None else plan.box_start
    p_R = np.array([bx + disp[0], by + disp[1], box_rest_z_R(task)])
    yaw = byaw + disp[2]
    d.qpos[bq:bq + 3] = T_WR[:3, :3] @ p_R + T_WR[:3, 3]
    d.qpos[bq + 3:bq + 7] = [np.cos((yaw + task.yaw_W_R) / 2), 0, 0, np.sin((yaw + task.yaw_W_R) / 2)]
    qs, vs, ms = idx.qpos, idx.qvel, idx.motors
    d.qpos[qs] = ref.q_t[0] + plan.dq_true
    d.qpos[idx.finger_qpos] = grip[0]
    d.ctrl[idx.gripper_act] = grip[0]
    mujoco.mj_forward(m, d)
    s_f = m.sensor_adr[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SENSOR, "ft_force")]
    s_t = m.sensor_adr[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SENSOR, "ft_torque")]
    sensor = np.r_[s_f:s_f + 3, s_t:s_t + 3]
    rest = d.sensordata[sensor].copy()

    state = ControlState(7, tool=shadow)
    tau0 = d.qfrc_bias[vs].copy()
    filt.reset(tau0)
    jacp = np.zeros((3, m.nv))
    mg = task.box_mass * GRAVITY
    dq_true, dq_est = plan.dq_true, plan.dq_est
    L_q = np.zeros((n_log, 7))
    L_tau = np.zeros((n_log, 7))
    L_w = np.zeros((n_log, 6))
    L_bp = np.zeros((n_log, 3))
    L_bR = np.zeros((n_log, 3, 3))
    tau_abs_max = np.zeros(7)
    pen = pen_grip = 0.0  # deepest penetration: box/robot vs environment, and gripper pads vs box
    is_grip = np.zeros(m.ngeom, bool)
    is_grip[idx.gripper_geoms] = True
    step1, step2, jac_site = mujoco.mj_step1, mujoco.mj_step2, mujoco.mj_jacSite
    qpos, qvel, bias, ctrl_arr, sdata = d.qpos, d.qvel, d.qfrc_bias, d.ctrl, d.sensordata
    ga, ts = idx.gripper_act, idx.tool_site
    # plain python floats in the loop (numpy scalars compare slower); payload weight 0 if disabled
    held_l = (np.asarray(held) * (1.0 if p.payload_compensation else 0.0)).tolist()
    grip_l = np.asarray(grip).tolist()
    h_prev = 1.0
    wall0 = time.perf_counter()
    for k in range(n):
        step1(m, d)
        np.subtract(qpos[qs], dq_true, out=state.q)
        state.qd[:] = qvel[vs]
        state.bias[:] = bias[vs]
        if shadow is not None:
            np.add(state.q, dq_est, out=shadow.q)
        h = held_l[k]
        if h > 0.0:
            jac_site(m, d, jacp, None, ts)
            np.multiply(jacp[2, vs], h * mg, out=state.tau_payload)
        elif h_prev > 0.0:
            state.tau_payload[:] = 0.0
        h_prev = h
        tau = filt(ctrl(k, state))
        ctrl_arr[ms] = tau
        ctrl_arr[ga] = grip_l[k]
        step2(m, d)
        if k % log_every == 0:
            j = k // log_every
            L_q[j] = qpos[qs]
            L_tau[j] = tau
            L_w[j] = sdata[sensor]
            L_bp[j] = d.xpos[box_b]
            L_bR[j] = d.xmat[box_b].reshape(3, 3)
            np.maximum(tau_abs_max, np.abs(tau), out=tau_abs_max)
            if on_frame is not None and k % frame_every == 0:
                on_frame(d, k)
            if d.ncon:
                con = d.contact
                dist = con.dist
                grip_c = is_grip[con.geom1] | is_grip[con.geom2]
                if (~grip_c).any():
                    pen = max(pen, float(-dist[~grip_c].min()))
                if grip_c.any():
                    pen_grip = max(pen_grip, float(-dist[grip_c].min()))
    wall = time.perf_counter() - wall0
    # final state checks
    wrench = -(L_w - rest)
    T_RW = np.linalg.inv(T_WR)
    p_RB = L_bp @ T_RW[:3, :3].T + T_RW[:3, 3]
    R_RB = T_RW[:3, :3] @ L_bR
    box_pose = np.concatenate([p_RB, matrix_to_quat(R_RB, "wxyz")], 1)
    gg = set(idx.gripper_geoms.tolist())
    touching = any((c.geom1 in gg and c.geom2 in box_geoms) or (c.geom2 in gg and c.geom1 in box_geoms)
                   for c in (d.contact[i] for i in range(d.ncon)))
    checks = seated_checks(p_RB[-1], R_RB[-1], touching, r.success)
    t_log = t_ctrl[::log_every][:n_log]
    return TrialResult(index=index, displacement=np.asarray(disp, float), t=t_log, q=L_q, tau=L_tau, wrench=wrench,
                       box_pose=box_pose, success=bool(checks["success"]), checks=checks,
                       interventions=int(filt.interventions), filter=filt.summary(), penetration_mm=pen * 1e3,
                       grip_penetration_mm=pen_grip * 1e3,
                       wall_s=wall, sim_s=n * r.timestep, tau_abs_max=tau_abs_max)


def seated_checks(p_RB: np.ndarray, R_RB: np.ndarray, touching: bool, crit: SuccessCriteria) -> dict:
    """The success test on the final box pose in {R} (see SuccessCriteria)."""
    tilt = float(np.degrees(np.arccos(np.clip(R_RB[2, 2], -1.0, 1.0))))
    ok_xy = bool(max(abs(p_RB[0]), abs(p_RB[1])) * 1e3 <= crit.pos_tol_mm)
    ok_z = bool(abs(p_RB[2]) * 1e3 <= crit.height_tol_mm)
    ok_tilt = tilt <= crit.tilt_tol_deg
    released = not touching
    success = ok_xy and ok_z and ok_tilt and (released or not crit.require_released)
    return {"success": bool(success), "xy_mm": [float(p_RB[0] * 1e3), float(p_RB[1] * 1e3)],
            "z_mm": float(p_RB[2] * 1e3), "tilt_deg": tilt, "released": bool(released)}


def sample_displacements(cfg: Displacement, n: int, rng: np.random.Generator) -> np.ndarray:
    """(n, 3) [dx m, dy m, dyaw rad]."""
    if cfg.seed is not None:
        rng = np.random.default_rng(cfg.seed)
    scale = np.array([cfg.pos_mm * 1e-3, cfg.pos_mm * 1e-3, np.deg2rad(cfg.yaw_deg)]) * cfg.scale
    if cfg.distribution == "normal":
        return rng.normal(0.0, 1.0, (n, 3)) * scale
    return rng.uniform(-1.0, 1.0, (n, 3)) * scale


def run_trials(plan: ReplayPlan, displacements: np.ndarray, workers: int | None = None,
               progress=None) -> list[TrialResult]:
    """Run every trial, in parallel across processes (``replay.workers``; 1 = in this process)."""
    import multiprocessing as mp

    n = len(displacements)
    w = plan.replay.workers if workers is None else workers
    outer = mp.get_start_method(allow_none=True)
    foreign = outer not in (None, "fork", "spawn", "forkserver")  # inside a joblib/loky worker
    if not w:  # 0 = all cores, but a launcher job (Hydra joblib) already shares them with its siblings
        w = 1 if foreign else (os.cpu_count() or 1)
    w = min(n, w)
    jobs = [(i, displacements[i]) for i in range(n)]
    wrap = progress or (lambda it, **kw: it)
    if w <= 1:
        _init_worker(plan)
        return [_run_one(j) for j in wrap(jobs, total=n)]
    ctx = mp.get_context("spawn")  # no fork after torch/OpenMP threads
    # a spawned child re-applies the parent's *global* start method; inside a joblib/loky worker
    # (Hydra's joblib launcher) that is 'loky', which a fresh interpreter does not know
    if foreign:
        mp.set_start_method("spawn", force=True)
    try:
        with ctx.Pool(w, initializer=_init_worker, initargs=(plan,)) as pool:
            out = list(wrap(pool.imap(_run_one, jobs), total=n))
    finally:
        if foreign:
            mp.set_start_method(outer, force=True)
    return sorted(out, key=lambda r: r.index)


# ---------------------------------------------------------------------------------------------
# a scripted task (tests and benchmarks run the replay without the upstream stages)


def scripted_task(task, robot_cfg=None, T_R_S: np.ndarray | None = None, time_scale: float = 1.0,
                  rate: float = 100.0, press: float = 0.002, twist_deg: float = 2.0):
    """(Placement, Reference) of a hand-scripted box-in-box path solved by IK at base T_R_S.

    Phases as the synthetic person's (lfd.synth.person): hold, descend, close, lift, carry, align,
    insert (pressing ``press`` m into the floor), twist about z and back, open, retreat;
    durations x ``time_scale``. The Reference carries no wrench statistics.
    """
    from lfd.geometry import rot_z, se3_from_Rp, se3_inv, so3_log
    from lfd.kinematics.robot import Gen3Model
    from lfd.sim.scene import box_rest_z_R
    from lfd.types import Placement, Reference

    model = Gen3Model(robot_cfg)
    base_z = model.cfg.base_z if model.cfg.base_z is not None else task.table_height - task.p_W_R[2]
    if T_R_S is None:
        T_R_S = se3_from_Rp(rot_z(np.pi / 2), np.array([-0.12, -0.42, base_z]))
    bx, by, byaw = task.box_start
    z_grasp = box_rest_z_R(task) + task.grasp_height
    z_seat = task.grasp_height
    lift = 0.08
    d_open, d_box = task.gripper.open_width - 0.01, task.box_size
    tw = np.deg2rad(twist_deg)
    # (duration, x, y, z, yaw, d): keyframes reached at the end of each segment
    keys = [
        (0.8, bx, by, z_grasp + 0.06, byaw, d_open),  # hold
        (1.3, bx, by, z_grasp, byaw, d_open),  # descend
        (0.8, bx, by, z_grasp, byaw, d_box),  # close
        (1.5, bx, by, z_grasp + lift, byaw, d_box),  # lift
        (4.0, 0.0, 0.0, z_seat + task.wall_height + 0.02, 0.0, d_box),  # carry
        (1.2, 0.0, 0.0, z_seat + task.wall_height + 0.006, 0.0, d_box),  # align
        (3.0, 0.0, 0.0, z_seat - press, 0.0, d_box),  # insert
        (0.5, 0.0, 0.0, z_seat - press, 0.0, d_box),  # settle
        (1.2, 0.0, 0.0, z_seat - press, tw, d_box),  # twist
        (1.2, 0.0, 0.0, z_seat - press, -tw, d_box),
        (1.2, 0.0, 0.0, z_seat - press, 0.0, d_box),
        (0.8, 0.0, 0.0, z_seat, 0.0, d_open),  # open
        (2.0, 0.0, 0.0, z_seat + 0.10, 0.0, d_open),  # retreat
    ]
    dur = np.array([k[0] for k in keys]) * time_scale
    tk = np.concatenate([[0.0], np.cumsum(dur)])
    vals = np.array([k[1:] for k in keys])
    vals = np.vstack([vals[:1], vals])
    t = np.arange(int(np.floor(tk[-1] * rate)) + 1) / rate
    seg = np.clip(np.searchsorted(tk, t, side="right") - 1, 0, len(keys) - 1)
    s = np.clip((t - tk[seg]) / dur[seg], 0, 1)
    s = s**3 * (10 - 15 * s + 6 * s**2)  # minimum jerk
    x = vals[seg] + (vals[seg + 1] - vals[seg]) * s[:, None]
    R = rot_z(x[:, 3]) @ np.diag([1.0, -1.0, -1.0])
    T_R_G = se3_from_Rp(R, x[:, :3])
    # IK: sequential damped Gauss-Newton (warm start from the previous sample; the first from home)
    q = ik_path(se3_inv(T_R_S) @ T_R_G, model.home, robot_cfg, q_lower=model.q_lower, q_upper=model.q_upper)
    T_target = se3_inv(T_R_S) @ T_R_G
    qd = np.gradient(q, t, axis=0)
    Tc = model.fk(q).detach().numpy()
    err_p = np.linalg.norm(Tc[:, :3, 3] - T_target[:, :3, 3], axis=1)
    err_r = np.linalg.norm(so3_log(T_target[:, :3, :3] @ np.swapaxes(Tc[:, :3, :3], 1, 2)), axis=1)
    J = model.jacobian(q).detach().numpy()
    man = np.sqrt(np.abs(np.linalg.det(J @ np.swapaxes(J, 1, 2))))
    yaw = float(np.arctan2(T_R_S[1, 0], T_R_S[0, 0]))
    best = np.array([T_R_S[0, 3], T_R_S[1, 3], yaw])
    placement = Placement(bases=best[None], score=np.array([man.mean()]), feasible=np.array([True]), best=best,
                          T_R_S=T_R_S, t=t, q=q, qd=qd, d=x[:, 4], manipulability=man, err_pos=err_p, err_rot=err_r)
    cov = np.tile(np.eye(7) * 1e-8, (len(t), 1, 1))
    reference = Reference(t=t, p=x[:, :3], R=R, d=x[:, 4], cov=cov, regressor="scripted")
    return placement, reference


def ik_path(T_S_E: np.ndarray, q0: np.ndarray, robot_cfg=None, iters_first: int = 300, iters: int = 8,
            q_lower=None, q_upper=None, null_gain: float = 0.05) -> np.ndarray:
    """Joint path (T, 7) reaching the tool poses T_S_E (T, 4, 4), each warm-started from the previous.

    Damped least squares on MuJoCo's kinematics of the arm alone (fast per sample), with a small
    null-space pull towards q0 to keep the redundancy continuous.
    """
    from lfd.geometry import so3_log

    kin = _ShadowKinematics(robot_cfg)
    q = np.asarray(q0, float).copy()
    out = np.zeros((len(T_S_E), 7))
    for i, Tt in enumerate(T_S_E):
        for _ in range(iters_first if i == 0 else iters):
            kin.q[:] = q
            T, J = kin()
            e = np.r_[Tt[:3, 3] - T[:3, 3], so3_log(Tt[:3, :3] @ T[:3, :3].T)]
            Jpinv = np.linalg.solve(J @ J.T + 1e-6 * np.eye(6), J).T
            null = null_gain * (q0 - q)
            q = q + Jpinv @ e + null - Jpinv @ (J @ null)
            if q_lower is not None:
                q = np.clip(q, q_lower, q_upper)
            if np.abs(e).max() < 1e-10:
                break
        out[i] = q
    return out


def grasp_box_start(t, q_hat, d, T_R_S, task, robot_cfg=None, grasp_width_tol: float = 0.004) -> np.ndarray | None:
    """[x, y, yaw] in {R} of a box under the planned grasp: the tool pose T_R_S FK(q_hat) when d(t)
    first falls below box_size + tol (None if the path never closes). yaw folded into (-45, 45] deg."""
    from lfd.kinematics.robot import Gen3Model

    closed = np.flatnonzero(np.asarray(d) < task.box_size + grasp_width_tol)
    if closed.size == 0:
        return None
    T = np.asarray(T_R_S, float) @ Gen3Model(robot_cfg).fk(np.asarray(q_hat)[closed[:1]]).detach().numpy()[0]
    yaw = float(np.arctan2(T[1, 0], T[0, 0]))  # R_R_G = Rz(yaw) diag(1, -1, -1)
    yaw = (yaw + np.pi / 4) % (np.pi / 2) - np.pi / 4  # the square box looks the same every 90 deg
    return np.array([T[0, 3], T[1, 3], yaw])


def render_trial(plan: ReplayPlan, disp: np.ndarray, n_frames: int, path, camera: str = "overview",
                 size: tuple[int, int] = (360, 480)) -> str:
    """Re-run one trial in this process and save ``n_frames`` offscreen frames as one contact sheet."""
    import mujoco

    _init_worker(plan)
    W = dict(_WORKER)
    m = W["m"]
    n = len(W["t_ctrl"])
    log_every = max(1, int(round(1.0 / (plan.replay.log_rate_hz * plan.replay.timestep))))
    every = max(log_every, (n // max(n_frames, 1)) // log_every * log_every)
    renderer = mujoco.Renderer(m, *size)
    frames, times = [], []

    def grab(d, k):
        if len(frames) < n_frames:
            renderer.update_scene(d, camera=camera)
            frames.append(renderer.render().copy())
            times.append(W["t_ctrl"][k])

    res = run_trial(0, np.asarray(disp, float), on_frame=grab, frame_every=every, **W)
    renderer.close()
    plt = pyplot()

    cols = min(4, len(frames))
    rows = (len(frames) + cols - 1) // cols
    fig, axs = plt.subplots(rows, cols, figsize=(3.2 * cols, 2.5 * rows), squeeze=False)
    for ax in axs.flat:
        ax.axis("off")
    for ax, img, t in zip(axs.flat, frames, times):
        ax.imshow(img)
        ax.set_title(f"t = {t:.1f} s", fontsize=8)
    fig.suptitle(f"replay trial 0 ({'seated' if res.success else 'not seated'})", fontsize=10)
    save_figure(fig, path, dpi=110)
    return str(path)
