"""What a replay trial logs and senses: the F/T sensor's output from the physics' support reaction, the box
pose in {R}, and whether the gripper still touches the box."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from lfd.geometry import matrix_to_quat
from lfd.world import ft_sensor as FT

if TYPE_CHECKING:
    from lfd.sim.plan import ReplayPlan


def ft_columns(m) -> np.ndarray:
    """(6,) sensordata columns of the support reaction on the receptacle: force then torque."""
    import mujoco

    s_f = m.sensor_adr[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SENSOR, "ft_force")]
    s_t = m.sensor_adr[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SENSOR, "ft_torque")]
    return np.r_[s_f : s_f + 3, s_t : s_t + 3]


def sensed_wrench(plan: ReplayPlan, t_ctrl, t_log, raw_steps, sensor_cfg, rng) -> np.ndarray:
    """The F/T sensor's output on the log clock from the raw support reaction at every physics step
    (``len(t_ctrl) * replay.physics_substeps`` rows): the same sensor model and processing as the
    demonstrations'."""
    r = plan.replay
    log_every = max(1, int(round(1.0 / (r.log_rate_hz * r.timestep))))
    sub = int(r.physics_substeps)
    ts = FT.sample_times(t_ctrl[-1] - t_ctrl[0], sensor_cfg, t_ctrl[0])
    t_phys = t_ctrl[0] + np.arange(len(t_ctrl) * sub) * (r.timestep / sub)
    raw, _ = FT.sense(t_phys, raw_steps, ts, sensor_cfg, rng)
    w_s, _ = FT.tare(ts, raw, sensor_cfg.tare_s)
    return FT.box_average(ts, w_s, t_log, 1.0 / r.log_rate_hz if log_every > 1 else None)


def box_pose_R(T_WR, p_WB, R_WB):
    """World box positions (L,3) and rotations (L,3,3) -> (pose (L,7) xyz+wxyz in {R}, p_RB, R_RB)."""
    T_RW = np.linalg.inv(T_WR)
    p_RB = p_WB @ T_RW[:3, :3].T + T_RW[:3, 3]
    R_RB = T_RW[:3, :3] @ R_WB
    return np.concatenate([p_RB, matrix_to_quat(R_RB, "wxyz")], 1), p_RB, R_RB


def gripper_touches_box(d, idx, box_geoms) -> bool:
    """Any contact between a gripper geom and the box in ``d``'s contact list."""
    gg = set(idx.gripper_geoms.tolist())
    return any(
        (c.geom1 in gg and c.geom2 in box_geoms) or (c.geom2 in gg and c.geom1 in box_geoms)
        for c in (d.contact[i] for i in range(d.ncon))
    )
