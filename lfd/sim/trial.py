"""One replay trial: the robot follows q_hat(t) in MuJoCo under a 1 kHz Python control loop.

``ReplayPlan`` holds what a trial needs (picklable); :func:`run_trial` runs one displaced trial on a
compiled model; ``lfd.sim.pool`` runs many in parallel. mujoco is imported inside functions.
"""
from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from lfd.control.controllers import ControlReference, ControlState
from lfd.control.safety import TorqueLimitFilter
from lfd.geometry import interp_se3, matrix_to_quat
from lfd.kinematics.robot import Gen3Model
from lfd.sim.config import ReplayConfig
from lfd.sim.robot import add_robot, robot_spec
from lfd.sim.success import seated_checks
from lfd.world.scene import GRAVITY, T_W_R, box_rest_z_R, build_scene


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
    spec = build_scene(plan.task)
    add_robot(spec, plan.task, plan.T_W_S_true, plan.robot)
    spec.option.timestep = plan.replay.timestep
    spec.option.impratio = plan.replay.impratio
    return spec.compile()


class ShadowKinematics:
    """The controller's own model (arm alone, base at the origin): tool pose and Jacobian in {S}."""

    def __init__(self, robot_cfg):
        import mujoco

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
    r = plan.replay
    n = plan.n_steps
    t_ctrl = plan.t[0] - r.start_s + np.arange(n) * r.timestep
    q = np.stack([np.interp(t_ctrl, plan.t, plan.q_hat[:, j]) for j in range(7)], 1)
    qd = np.stack([np.interp(t_ctrl, plan.t, plan.qd_hat[:, j]) for j in range(7)], 1)
    inside = (t_ctrl >= plan.t[0]) & (t_ctrl <= plan.t[-1])
    qd[~inside] = 0.0
    T_S_E = None
    if needs_tool:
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


def run_trial(index, disp, *, plan, m, d, ctrl, idx, t_ctrl, ref, grip, held, shadow, on_frame=None,
              frame_every: int = 0) -> TrialResult:
    """One closed-loop trial: 1 kHz Python control loop around mj_step1/mj_step2."""
    import mujoco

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


def grasp_box_start(t, q_hat, d, T_R_S, task, robot_cfg=None, grasp_width_tol: float = 0.004) -> np.ndarray | None:
    """[x, y, yaw] in {R} of a box under the planned grasp: the tool pose T_R_S FK(q_hat) when d(t)
    first falls below box_size + tol (None if the path never closes). yaw folded into (-45, 45] deg."""
    closed = np.flatnonzero(np.asarray(d) < task.box_size + grasp_width_tol)
    if closed.size == 0:
        return None
    T = np.asarray(T_R_S, float) @ Gen3Model(robot_cfg).fk(np.asarray(q_hat)[closed[:1]]).detach().numpy()[0]
    yaw = float(np.arctan2(T[1, 0], T[0, 0]))  # R_R_G = Rz(yaw) diag(1, -1, -1)
    yaw = (yaw + np.pi / 4) % (np.pi / 2) - np.pi / 4  # the square box looks the same every 90 deg
    return np.array([T[0, 3], T[1, 3], yaw])
