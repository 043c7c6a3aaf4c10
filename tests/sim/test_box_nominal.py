"""The undisplaced box start: 'seat' keeps the demonstrations' in-hand offset, 'grasp' centres the box."""
import numpy as np

from lfd.kinematics.robot import Gen3Model, RobotConfig
from lfd.sim.config import ReplayConfig
from lfd.sim.trial import grasp_box_start, nominal_box_start, seat_box_start
from lfd.testing.replay import scripted_task
from lfd.world.task import TaskConfig

TASK = TaskConfig()


def _rz(a):
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, -s, 0, 0], [s, c, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1.0]])


def test_seat_start_is_where_the_planned_release_seats_the_box():
    placement, _ = scripted_task(TASK, RobotConfig(), time_scale=0.5, rate=50.0)
    t, q, d, T = placement.t, placement.q, placement.d, placement.T_R_S
    gm = Gen3Model()
    seat = seat_box_start(t, q, d, T, TASK)
    grasp = grasp_box_start(t, q, d, T, TASK)
    # the scripted path grasps the box centred and seats it at {R}: both starts agree
    np.testing.assert_allclose(seat, grasp, atol=2e-4)
    # the whole plan shifted by 1 mm and turned by 0.5 deg about {R}'s z (a release off the receptacle,
    # as when the demonstrator held the box off centre): the box centred under the grasp would be seated
    # 1 mm off; the seat start moves the box by the inverse, so the release puts it back at {R}
    off = _rz(np.deg2rad(0.5))
    off[:3, 3] = [1e-3, -0.5e-3, 0.0]
    T2 = off @ T
    s2, g2 = seat_box_start(t, q, d, T2, TASK), grasp_box_start(t, q, d, T2, TASK)
    closed = np.flatnonzero(d < TASK.box_size + 0.004)
    T_g, T_r = T2 @ gm.fk(q[closed[[0, -1]]]).numpy()
    box = np.eye(4)
    box[:3, :3] = _rz(s2[2])[:3, :3]
    box[:2, 3] = s2[:2]
    box[2, 3] = (T_g @ np.linalg.inv(T_r))[2, 3]  # its height on the table (the start gives x, y, yaw)
    seated = T_r @ np.linalg.inv(T_g) @ box  # the box carried rigidly from the grasp to the release
    np.testing.assert_allclose(seated[:2, 3], [0.0, 0.0], atol=2e-5)
    assert np.linalg.norm(g2[:2] - grasp[:2]) > 0.9e-3  # 'grasp' follows the shifted plan
    # the dispatcher: 'task' leaves the start to task.box_start
    assert nominal_box_start(ReplayConfig(box_nominal="task"), t, q, d, T, TASK) is None
    np.testing.assert_array_equal(nominal_box_start(ReplayConfig(), t, q, d, T, TASK), seat)
    np.testing.assert_array_equal(nominal_box_start(ReplayConfig(box_nominal="grasp"), t, q, d, T, TASK), grasp)
