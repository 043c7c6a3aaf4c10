"""The released box's landings at the finer physics step (lfd.sim.landing): how deep they sink."""

import numpy as np
import pytest

from lfd.kinematics.robot import robot_config
from lfd.sim.config import ReplayConfig
from lfd.sim.landing import release_step
from lfd.sim.pool import run_trials
from lfd.testing.replay import scripted_plan, scripted_task
from lfd.world.task import TaskConfig

TASK = TaskConfig()
ROBOT = robot_config()
JAM = [0.0, 0.003, 0.0]  # 3 mm off in y: the scripted path presses the box onto the rim, released it tumbles
SEAT = [0.0, 0.0, 0.0]


@pytest.fixture(scope="module")
def scripted():
    return scripted_task(TASK, ROBOT, time_scale=0.5, rate=50.0)


def _plan(placement, **replay):
    return scripted_plan(placement, TASK, ROBOT, ReplayConfig(workers=1, settle_s=0.5, **replay))


def test_release_step_is_where_the_fingers_start_to_open():
    grip = np.r_[np.zeros(5), np.linspace(0, 1, 5), np.ones(4), np.linspace(1, 0, 6)[1:], np.zeros(3)]
    assert release_step(grip) == 14  # the first sample after the last fully closed one
    assert release_step(np.zeros(10)) == 10  # never closes: no landing window
    assert release_step(np.r_[np.zeros(3), np.ones(4)]) == 7  # never opens


def test_a_box_tumbling_off_the_rim_lands_shallower_at_the_finer_step(scripted):
    placement, _ = scripted
    jam, seat = run_trials(_plan(placement), np.array([JAM, SEAT]), workers=1)
    (plain,) = run_trials(_plan(placement, landing_refine=1), np.array([JAM]), workers=1)
    # the same outcome: jammed tilted on the rim either way
    assert not jam.success and not plain.success
    assert jam.checks["tilt_deg"] > 20 and plain.checks["tilt_deg"] > 20
    # the same contact material at both steps (one contact world): the finer step only shortens the
    # detection lag, so the corner lands shallower, but not within 0.1 mm (~0.12 mm; docs/concepts.md)
    assert jam.penetration_by_pair_mm["held-fixed"] < plain.penetration_by_pair_mm["held-fixed"]
    assert jam.penetration_by_pair_mm["held-fixed"] <= 0.15
    assert jam.penetration_by_pair_mm["pad-held"] <= 0.5
    # only the landing runs at the finer step (the trial is 10.5 s, the box tumbles for < 1 s)
    assert 0.1 < jam.landing_refined_s < 1.5 and plain.landing_refined_s == 0.0
    assert seat.success and seat.landing_refined_s < 0.05
    # the worker's model gets its own step back: a seated trial after the jammed one is the same as alone
    (alone,) = run_trials(_plan(placement), np.array([SEAT]), workers=1)
    np.testing.assert_array_equal(seat.box_pose, alone.box_pose)
    np.testing.assert_array_equal(seat.q, alone.q)
