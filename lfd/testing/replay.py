"""A hand-scripted task for the replay: tests and benchmarks run it without the upstream stages."""

from __future__ import annotations

import numpy as np

from lfd.geometry import rot_z, se3_from_Rp, se3_inv, so3_log
from lfd.kinematics.robot import RobotModel
from lfd.sim.config import ReplayConfig
from lfd.sim.own_model import OwnModel
from lfd.sim.plan import ReplayPlan
from lfd.types import Placement, Reference
from lfd.world.scene import T_W_R, box_rest_z_R


def scripted_task(
    task,
    robot_cfg=None,
    T_R_S: np.ndarray | None = None,
    time_scale: float = 1.0,
    rate: float = 100.0,
    press: float = 0.002,
    twist_deg: float = 2.0,
):
    """(Placement, Reference) of a hand-scripted box-in-box path solved by IK at base T_R_S.

    Phases as the synthetic person's (lfd.synth.person): hold, descend, close, lift, carry, align,
    insert (pressing ``press`` m into the floor), twist about z and back, open, retreat;
    durations x ``time_scale``. The Reference carries no wrench statistics.
    """
    model = RobotModel(robot_cfg)
    base_z = model.cfg.base_z if model.cfg.base_z is not None else task.table_height - task.p_W_R[2]
    if T_R_S is None:
        T_R_S = se3_from_Rp(rot_z(np.pi / 2), np.array([-0.12, -0.42, base_z]))
    bx, by, byaw = task.part_start
    z_grasp = box_rest_z_R(task) + task.grasp_height
    z_seat = task.grasp_height
    lift = 0.08
    d_open, d_box = task.gripper.open_width - 0.01, task.part_width
    tw = np.deg2rad(twist_deg)
    # (duration, x, y, z, yaw, d): keyframes reached at the end of each segment
    keys = [
        (0.8, bx, by, z_grasp + 0.06, byaw, d_open),  # hold
        (1.3, bx, by, z_grasp, byaw, d_open),  # descend
        (0.8, bx, by, z_grasp, byaw, d_box),  # close
        (1.5, bx, by, z_grasp + lift, byaw, d_box),  # lift
        (4.0, 0.0, 0.0, z_seat + task.depth + 0.02, 0.0, d_box),  # carry
        (1.2, 0.0, 0.0, z_seat + task.depth + 0.006, 0.0, d_box),  # align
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
    placement = Placement(
        bases=best[None],
        score=np.array([man.mean()]),
        feasible=np.array([True]),
        best=best,
        T_R_S=T_R_S,
        t=t,
        q=q,
        qd=qd,
        d=x[:, 4],
        manipulability=man,
        err_pos=err_p,
        err_rot=err_r,
    )
    cov = np.tile(np.eye(7) * 1e-8, (len(t), 1, 1))
    reference = Reference(t=t, p=x[:, :3], R=R, d=x[:, 4], cov=cov, regressor="scripted")
    return placement, reference


def ik_path(
    T_S_E: np.ndarray,
    q0: np.ndarray,
    robot_cfg=None,
    iters_first: int = 300,
    iters: int = 8,
    q_lower=None,
    q_upper=None,
    null_gain: float = 0.05,
) -> np.ndarray:
    """Joint path (T, 7) reaching the tool poses T_S_E (T, 4, 4), each warm-started from the previous.

    Damped least squares on MuJoCo's kinematics of the arm alone (fast per sample), with a small
    null-space pull towards q0 to keep the redundancy continuous.
    """
    kin = OwnModel(robot_cfg)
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


def scripted_plan(placement: Placement, task, robot, replay=None, controller: str | dict = "joint_impedance", **plan):
    """The ``ReplayPlan`` of a scripted placement (``scripted_task``) on an exact robot (no joint offsets):
    ``replay`` a ``ReplayConfig`` (default: 1 worker, 0.5 s settle), ``controller`` a name or a section,
    ``plan`` further ``ReplayPlan`` fields."""
    n = placement.q.shape[1]
    return ReplayPlan(
        task=task,
        robot=robot,
        replay=replay if replay is not None else ReplayConfig(workers=1, settle_s=0.5),
        controller={"name": controller} if isinstance(controller, str) else controller,
        plugin_dirs=[],
        T_W_S_true=T_W_R(task) @ placement.T_R_S,
        dq_true=plan.pop("dq_true", np.zeros(n)),
        dq_est=plan.pop("dq_est", np.zeros(n)),
        t=placement.t,
        q_hat=plan.pop("q_hat", placement.q),
        qd_hat=placement.qd,
        d=placement.d,
        **plan,
    )
