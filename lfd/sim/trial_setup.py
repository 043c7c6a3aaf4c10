"""What a replay trial sets up before its control loop, shared by the Python engine (``lfd.sim.trial``)
and the native one (``lfd.sim.native``): the compiled scene with the robot at its true base, the
controller's own model, its targets on the control clock, the trial's physics draws and its start state.
mujoco is imported inside functions.
"""

from __future__ import annotations

import numpy as np

from lfd.control.controllers import ControlReference
from lfd.control.schedule import demo_schedule
from lfd.errors import LfdError
from lfd.geometry import interp_se3
from lfd.kinematics.robot import RobotModel
from lfd.sim.own_model import OwnModel
from lfd.sim.plan import ReplayPlan
from lfd.sim.robot import add_robot
from lfd.world.scene import T_W_R, box_rest_z_R, build_scene, check_step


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
