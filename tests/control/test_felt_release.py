"""The felt release (``task.release.mode=felt``): the fingers open once the F/T sensor at {R} feels the held
part press on the fixed part, at most ``wait_s`` later than planned."""

from __future__ import annotations

import numpy as np
import pytest

import lfd
from lfd.control.adaptation import Observation
from lfd.control.felt_release import ReleaseGate, clear_sample, opening_sample, release_room_s
from lfd.kinematics.robot import robot_config
from lfd.pipeline import stage_hashes
from lfd.sim.config import ReplayConfig
from lfd.sim.pool import run_trials
from lfd.stages import SPECS
from lfd.testing.replay import scripted_plan, scripted_task
from lfd.world.task import ReleaseRule
from lfd.world.tasks.peg_in_hole import PegInHole


def _obs(t: float, fz: float | None, z: float = 0.0) -> Observation:
    w = np.zeros((0, 6)) if fz is None else np.tile([0, 0, fz, 0, 0, 0], (10, 1)).astype(float)
    T = np.eye(4)
    T[2, 3] = z  # the measured tool's height in {R}
    return Observation(t, t, np.zeros(len(w)), w, np.zeros(7), T, np.eye(4), np.zeros(6), True)


def test_the_gate_holds_at_the_opening_descends_and_lets_go_when_felt_or_after_its_wait():
    grip = np.r_[np.linspace(0, 1, 5), np.ones(5), [0.75, 0.5, 0.25, 0.0]]
    assert opening_sample(grip) == 9 and opening_sample(np.zeros(4)) is None  # the last closed sample
    assert clear_sample(grip, 9, 0.6, 0.2, 2) == 13  # travel < 0.4 from sample 11 on, 2 samples of lag
    rule = ReleaseRule(mode="felt", press_N=1.0, wait_s=0.2, descent_mm_s=5.0)

    def gate():  # the reference tool rises at 0.1 m/s from its hold at tau 0.09 s
        return ReleaseGate(rule, 9, 0.09, 0.01, 13, lambda tau: 0.1 + 0.1 * max(0.0, tau - 0.09), 0.01)

    g, ev = gate(), []
    assert g(_obs(0.0, None), 0.0, 4, ev) == 1.0  # far from the opening: the clock runs
    assert g(_obs(0.08, None), 8.0, 4, ev) == pytest.approx(0.25)  # runs up to sample 9 and stops there
    # pressing {R} but going down with the tool (a part rubbing down a wall): held, the tool descends
    rates = [g(_obs(0.09 + 0.01 * i, -3.0, -5e-5 * i), 9.0, 4, ev) for i in range(5)]
    assert rates == [0.0] * 5 and not ev and g.dz == pytest.approx(-5 * 5e-5)
    # the tool stops (the part stands on the floor) while it presses: let go once the stall is seen
    rates = [g(_obs(0.14 + 0.01 * i, -3.0, -2.5e-4), 9.0, 4, ev) for i in range(4)]
    assert rates == [0.0, 0.0, 0.0, 1.0] and ev[-1]["event"] == "release felt" and ev[-1]["Fz_N"] == -3.0
    assert ev[-1]["waited_s"] == pytest.approx(0.09) and g.state == "opening"
    # the fingers open on the clock; the tool stays at its height (the rise to the period's end cancelled)
    dz = g.dz
    assert g(_obs(0.10, None), 9.0, 2, ev) == 1.0 and g.z_offset == pytest.approx(dz - 0.1 * 0.03)
    assert g(_obs(0.12, None), 13.0, 2, ev) == 1.0 and g.state == "released" and g.z_offset == pytest.approx(dz)
    # nothing felt: the fingers open after wait_s as planned
    g, ev = gate(), []
    g(_obs(0.08, None), 8.0, 4, ev)
    rates = [g(_obs(0.09 + 0.01 * i, -0.5), 9.0, 4, ev) for i in range(24)]  # the part's weight only
    assert rates[:19] == [0.0] * 19 and rates[19:] == [1.0] * 5 and ev[-1]["event"] == "release not felt"
    assert len(ev) == 1 and ev[-1]["descent_mm"] == pytest.approx(0.95)


def _peg_trial(task, press: float):
    robot = robot_config()
    placement, _ = scripted_task(task, robot, time_scale=0.5, rate=50.0, press=press)
    room = release_room_s(task)
    replay = ReplayConfig(workers=1, settle_s=0.5 + room)
    plan = scripted_plan(placement, task, robot, replay, adapt_room_s=room)
    return run_trials(plan, np.zeros((1, 3)), workers=1)[0]


def test_a_peg_planned_to_be_let_go_above_the_floor_is_set_down_on_it_when_the_release_is_felt():
    """The scripted path opens the fingers 1 mm above the hole's floor: as planned the peg drops onto it;
    felt, the tool takes it down until {R} feels it and the peg sinks less into the floor."""
    planned = _peg_trial(PegInHole(release={"mode": "planned"}), press=-0.001)
    felt = _peg_trial(PegInHole(release={"mode": "felt"}), press=-0.001)
    assert planned.success and felt.success
    (ev,) = felt.adaptation["events"]
    assert ev["event"] == "release felt" and 0.05 < ev["waited_s"] < 0.5 and ev["descent_mm"] > 0.5
    assert felt.penetration_mm < 0.5 * planned.penetration_mm, (felt.penetration_mm, planned.penetration_mm)
    assert planned.adaptation is None  # the planned release installs no runner


def test_the_planned_release_leaves_every_stage_hash_as_before_the_option():
    """``task.release`` at the planned mode is left out of the stage hashes (earlier runs and caches stay
    valid: the README's run, tests/e2e/test_readme_table.py, checks the default's); felt is a new replay."""
    box = stage_hashes(lfd.compose([]), SPECS)
    assert stage_hashes(lfd.compose(["task.release.press_N=3"]), SPECS) == box
    felt = stage_hashes(lfd.compose(["task.release.mode=felt"]), SPECS)
    assert felt["replay"] != box["replay"] and felt["analysis"] != box["analysis"]
    assert all(felt[s] == box[s] for s in ("demos", "filter", "regressor", "placement", "calibration"))  # not theirs
