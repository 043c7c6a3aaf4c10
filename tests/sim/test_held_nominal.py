"""The undisplaced held part's start (replay.held_nominal; the box here): 'seat' keeps the demonstrations'
in-hand offset, 'grasp' centres it."""

import numpy as np
import pytest

from lfd.kinematics.robot import RobotModel, robot_config
from lfd.sim.config import ReplayConfig
from lfd.sim.held_start import grasp_held_start, nominal_held_start, seat_held_start
from lfd.testing.replay import scripted_task
from lfd.world.task import TaskConfig

TASK = TaskConfig()


def _rz(a):
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, -s, 0, 0], [s, c, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1.0]])


def test_seat_start_is_where_the_planned_release_seats_the_box():
    placement, _ = scripted_task(TASK, robot_config(), time_scale=0.5, rate=50.0)
    t, q, d, T = placement.t, placement.q, placement.d, placement.T_R_S
    gm = RobotModel()
    seat = seat_held_start(t, q, d, T, TASK)
    grasp = grasp_held_start(t, q, d, T, TASK)
    # the scripted path grasps the box centred and seats it at {R}: both starts agree
    np.testing.assert_allclose(seat, grasp, atol=2e-4)
    # the whole plan shifted by 1 mm and turned by 0.5 deg about {R}'s z (a release off the receptacle,
    # as when the demonstrator held the box off centre): the box centred under the grasp would be seated
    # 1 mm off; the seat start moves the box by the inverse, so the release puts it back at {R}
    off = _rz(np.deg2rad(0.5))
    off[:3, 3] = [1e-3, -0.5e-3, 0.0]
    T2 = off @ T
    s2, g2 = seat_held_start(t, q, d, T2, TASK), grasp_held_start(t, q, d, T2, TASK)
    closed = np.flatnonzero(d < TASK.box_size + 0.004)
    T_g, T_r = T2 @ gm.fk(q[closed[[0, -1]]]).numpy()
    box = np.eye(4)
    box[:3, :3] = _rz(s2[2])[:3, :3]
    box[:2, 3] = s2[:2]
    box[2, 3] = (T_g @ np.linalg.inv(T_r))[2, 3]  # its height on the table (the start gives x, y, yaw)
    seated = T_r @ np.linalg.inv(T_g) @ box  # the box carried rigidly from the grasp to the release
    np.testing.assert_allclose(seated[:2, 3], [0.0, 0.0], atol=2e-5)
    assert np.linalg.norm(g2[:2] - grasp[:2]) > 0.9e-3  # 'grasp' follows the shifted plan
    # the dispatcher: 'task' (the default) leaves the start to task.box_start; 'seat' and 'grasp' are the plan's
    assert nominal_held_start(ReplayConfig(held_nominal="task"), t, q, d, T, TASK) is None
    np.testing.assert_array_equal(nominal_held_start(ReplayConfig(held_nominal="seat"), t, q, d, T, TASK), seat)
    np.testing.assert_array_equal(nominal_held_start(ReplayConfig(held_nominal="grasp"), t, q, d, T, TASK), grasp)


def test_by_default_the_box_starts_where_the_lab_puts_it_whatever_the_plan():
    """The default scenario is not computed from the plan: a plan shifted by 2 mm moves the 'grasp' start,
    not the default one, and a real trial's box lies at task.box_start plus the trial's displacement."""
    from lfd.api import replay_trial

    placement, _ = scripted_task(TASK, robot_config(), time_scale=0.5, rate=50.0)
    t, q, d, T = placement.t, placement.q, placement.d, placement.T_R_S
    off = np.eye(4)
    off[:3, 3] = [2e-3, -1e-3, 0.0]
    assert ReplayConfig().held_nominal == "task"
    assert nominal_held_start(ReplayConfig(), t, q, d, off @ T, TASK) is None
    assert np.linalg.norm(grasp_held_start(t, q, d, off @ T, TASK)[:2] - np.asarray(TASK.box_start[:2])) > 1.5e-3
    disp = np.array([1e-3, -2e-3, np.radians(2.0)])
    base = [T[0, 3], T[1, 3], np.arctan2(T[1, 0], T[0, 0])]
    r = replay_trial(t[:5], q[:5], d[:5], base, displacement=disp, base_z=T[2, 3], replay={"settle_s": 0.0})
    x, y, _, qw, _, _, qz = r.box_pose[0]
    np.testing.assert_allclose([x, y], np.asarray(TASK.box_start[:2]) + disp[:2], atol=1e-5)
    assert 2 * np.arctan2(qz, qw) == pytest.approx(TASK.box_start[2] + disp[2], abs=1e-4)
