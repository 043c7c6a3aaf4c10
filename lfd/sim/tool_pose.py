"""The simulated robot's tool pose {E} at logged joint angles, from the replay's own MuJoCo model
(the true base, and whatever else the simulated robot has that the controller's model lacks)."""

from __future__ import annotations

import numpy as np

from lfd.sim.plan import ReplayPlan
from lfd.sim.robot import RobotIndex
from lfd.sim.trial_setup import build_model
from lfd.sim.true_arm import tool_poses_in_R
from lfd.world.scene import T_W_R


def tool_poses_R(plan: ReplayPlan, q: np.ndarray) -> np.ndarray:
    """(N, 4, 4) T_R_E of the simulated robot at its true joint angles q (N, 7) (the replay's log)."""
    import mujoco

    m = build_model(plan)
    return tool_poses_in_R(m, mujoco.MjData(m), RobotIndex.of(m, plan.task), T_W_R(plan.task), q)
