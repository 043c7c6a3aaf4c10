"""The in-hand offset: the tool pose from the replay's own model, the carry moment, the box in the hand."""

import numpy as np

from lfd.analysis.seating import carry_index, fold_yaw_deg, in_hand_offsets
from lfd.kinematics.robot import RobotModel, robot_config
from lfd.sim.config import ReplayConfig
from lfd.sim.plan import ReplayPlan
from lfd.sim.tool_pose import tool_poses_R
from lfd.world.scene import T_W_R
from lfd.world.task import TaskConfig


def _rz(deg):
    c, s = np.cos(np.radians(deg)), np.sin(np.radians(deg))
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1.0]])


def test_tool_pose_of_the_simulated_robot_is_its_forward_kinematics_at_the_true_base():
    task, robot = TaskConfig(), robot_config()
    T_R_S = np.eye(4)
    T_R_S[:3, :3] = _rz(30)
    T_R_S[:3, 3] = [-0.6, 0.1, -0.2]
    plan = ReplayPlan(
        task=task,
        robot=robot,
        replay=ReplayConfig(),
        controller={"name": "joint_impedance"},
        plugin_dirs=[],
        T_W_S_true=T_W_R(task) @ T_R_S,
        dq_true=np.zeros(7),
        dq_est=np.zeros(7),
        t=np.zeros(2),
        q_hat=np.zeros((2, 7)),
        qd_hat=np.zeros((2, 7)),
        d=np.zeros(2),
    )
    model = RobotModel(robot)
    q = np.asarray(model.home) + np.random.default_rng(0).normal(0, 0.3, (4, 7))
    expect = T_R_S[None] @ model.fk(q).detach().numpy()
    np.testing.assert_allclose(tool_poses_R(plan, q), expect, atol=2e-6)


def test_in_hand_offset_is_the_box_against_where_the_demonstrations_held_it():
    H = np.eye(4)
    H[:3, 3] = [0.0, 0.0, -0.03]  # the demonstrations held the box 3 cm below the tool point
    T_R_E = np.tile(np.eye(4), (2, 1, 1))
    T_R_E[:, :3, :3] = np.diag([1.0, -1.0, -1.0])  # tool pointing down
    T_R_E[:, :3, 3] = [[0.1, 0.2, 0.3], [0.0, 0.0, 0.2]]
    B = T_R_E @ H[None]
    B[1, :3, 3] += [0.0, 0.002, 0.0]  # trial 1: the box sits 2 mm off in y of {R}
    B[1, :3, :3] = B[1, :3, :3] @ _rz(3.0)
    off = in_hand_offsets(T_R_E, B, H, 90.0)
    np.testing.assert_allclose(off["x_mm"], [0, 0], atol=1e-9)
    np.testing.assert_allclose(off["y_mm"], [0, 2.0], atol=1e-9)
    np.testing.assert_allclose(off["yaw_deg"], [0, 3.0], atol=1e-9)
    assert np.allclose(fold_yaw_deg(_rz(93.0)[None], 90.0), 3.0)  # the square box looks the same every 90 deg
    assert np.allclose(fold_yaw_deg(_rz(93.0)[None], 360.0), 93.0)  # a part with no symmetry: its own yaw
    assert np.allclose(fold_yaw_deg(_rz(-170.0)[None], 360.0), -170.0)
    z = np.array([[0.0, 0.05, 0.10, 0.02], [0.0, 0.001, 0.002, 0.0]])
    assert carry_index(z).tolist() == [2, -1]  # the second box never left the table
