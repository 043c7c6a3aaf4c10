"""The simulated robot's tool pose {E} at logged joint angles, from the replay's own MuJoCo model
(the true base, and whatever else the simulated robot has that the controller's model lacks)."""
from __future__ import annotations

import numpy as np

from lfd.sim.robot import RobotIndex
from lfd.sim.trial import ReplayPlan, build_model
from lfd.world.scene import T_W_R


def tool_poses_R(plan: ReplayPlan, q: np.ndarray) -> np.ndarray:
    """(N, 4, 4) T_R_E of the simulated robot at its true joint angles q (N, 7) (the replay's log)."""
    import mujoco

    m = build_model(plan)
    d = mujoco.MjData(m)
    idx = RobotIndex.of(m, plan.task)
    T_RW = np.linalg.inv(T_W_R(plan.task))
    out = np.tile(np.eye(4), (len(q), 1, 1))
    for i, qi in enumerate(np.asarray(q, float)):
        d.qpos[idx.qpos] = qi
        mujoco.mj_kinematics(m, d)
        out[i, :3, :3] = d.site_xmat[idx.tool_site].reshape(3, 3)
        out[i, :3, 3] = d.site_xpos[idx.tool_site]
    return T_RW[None] @ out
