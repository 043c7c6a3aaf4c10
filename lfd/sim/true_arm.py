"""The drawn robot at rest, as a calibration session sees it: true tool poses and encoder readings.

``TrueArm`` compiles the simulated robot (link-length errors included, at its true base, with the
task's gripper on the flange) without the box. At a static pose the joints carry the gravity
torques of the arm and the gripper, so its elastic joints deflect and the encoders read
``lfd.world.robot_error.RobotTruth.encoders`` of them; the mocap sees the true tool.
"""

from __future__ import annotations

import numpy as np

from lfd.kinematics.robot import RobotModel
from lfd.sim.robot import RobotIndex, add_robot, chain_links
from lfd.world.robot_error import RobotError, RobotTruth, draw_robot, large_actuators
from lfd.world.scene import T_W_R, build_scene


def tool_poses_in_R(m, d, idx: RobotIndex, T_W_R_: np.ndarray, q: np.ndarray) -> np.ndarray:
    """(N, 4, 4) T_R_E of the robot in the compiled model m (data d) at joint angles q (N, 7)."""
    import mujoco

    out = np.tile(np.eye(4), (len(np.atleast_2d(q)), 1, 1))
    for i, qi in enumerate(np.atleast_2d(np.asarray(q, float))):
        d.qpos[idx.qpos] = qi
        mujoco.mj_kinematics(m, d)
        out[i, :3, :3] = d.site_xmat[idx.tool_site].reshape(3, 3)
        out[i, :3, 3] = d.site_xpos[idx.tool_site]
    return np.linalg.inv(T_W_R_)[None] @ out


def draw_sim_robot(err: RobotError, T_R_S_nominal: np.ndarray, robot_cfg=None) -> RobotTruth:
    """:func:`lfd.world.robot_error.draw_robot` with one link error per joint origin of this robot's chain."""
    model = RobotModel(robot_cfg)
    return draw_robot(err, T_R_S_nominal, len(chain_links(model)), large_actuators(model.tau_max))


class TrueArm:
    """The simulated robot outside the replay: what markers on its tool and its encoders read at rest."""

    def __init__(self, truth: RobotTruth, robot_cfg, task):
        import mujoco

        self.mj = mujoco
        self.truth = truth
        self.T_W_R = T_W_R(task)
        spec = build_scene(task, box=False)
        add_robot(spec, task, self.T_W_R @ truth.T_R_S, robot_cfg, truth=truth)
        self.m = spec.compile()
        self.d = mujoco.MjData(self.m)
        self.idx = RobotIndex.of(self.m, task)

    def _at(self, q: np.ndarray):
        d = self.d
        d.qpos[:] = self.m.qpos0
        d.qvel[:] = 0.0
        d.qpos[self.idx.qpos] = q
        self.mj.mj_forward(self.m, d)

    def tool_in_R(self, q_link: np.ndarray) -> np.ndarray:
        """(N, 4, 4) true tool poses {E} in {R} at link angles q_link (N, 7)."""
        return tool_poses_in_R(self.m, self.d, self.idx, self.T_W_R, q_link)

    def load_torques(self, q_link: np.ndarray) -> np.ndarray:
        """(N, 7) joint torques that hold the arm and gripper still at q_link (gravity)."""
        out = np.empty((len(q_link), self.idx.qvel.stop - self.idx.qvel.start))
        for i, q in enumerate(np.atleast_2d(q_link)):
            self._at(q)
            out[i] = self.d.qfrc_bias[self.idx.qvel]
        return out

    def encoders(self, q_link: np.ndarray, rng: np.random.Generator | None) -> np.ndarray:
        """(N, 7) encoder readings at rest at link angles q_link: offsets, elastic deflection, noise."""
        return self.truth.encoders(q_link, self.load_torques(q_link), rng)
