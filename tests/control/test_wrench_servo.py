"""The ``wrench_servo`` adaptation: its law on observations, and a rim landing it turns into a seat."""

import dataclasses

import numpy as np
import pytest

from lfd import api, registry
from lfd.control.adaptation import AdaptContext, Observation
from lfd.errors import ConfigError
from lfd.sim.config import ReplayConfig
from lfd.sim.pool import run_trials
from lfd.testing.replay import scripted_task
from lfd.world.task import TaskConfig
from tests.sim.test_replay_trials import ROBOT, TASK, make_plan

T = np.linspace(0.0, 10.0, 1001)
SD = np.array([0.2, 0.2, 0.2, 0.01, 0.01, 0.01])  # the demonstrations' spread on each axis


def ctx(mean=None, cov=True):
    mean = np.zeros((len(T), 6)) if mean is None else mean
    return AdaptContext(
        t_ref=T,
        T_R_E_ref=np.tile(np.eye(4), (len(T), 1, 1)),
        d_ref=np.zeros(len(T)),
        t_grasp=1.0,
        t_release=9.0,
        wrench_t=T,
        wrench_mean=mean,
        wrench_cov=np.tile(np.diag(SD**2), (len(T), 1, 1)) if cov else None,
        task=TaskConfig(),
        period_s=0.01,
        sensor_rate_hz=1000.0,
    )


def servo(context=None, **params):
    pol = registry.build("adaptation", {"name": "wrench_servo", **params})
    pol.reset(context or ctx())
    return pol


RIM = TaskConfig().wall_height  # the tool this high above the reference's seated height (z = 0): the box on the rim


def obs(wrench, t=5.0, tau=5.0, grasped=True, offset=None, z=RIM):
    w = np.tile(np.asarray(wrench, float), (10, 1))
    T = np.eye(4)
    T[2, 3] = z
    return Observation(
        t=t,
        tau=tau,
        ts=t - 0.01 + np.arange(10) * 1e-3,
        wrench=w,
        q=np.zeros(7),
        T_R_E=T,
        T_R_E_ref=np.eye(4),
        offset=np.zeros(6) if offset is None else offset,
        grasped=grasped,
    )


def test_a_moment_moves_the_tool_toward_the_side_that_cancels_it():
    pol = servo()
    # the box bears on the rim at -y (M_x = y F_z > 0 with F_z < 0): the tool moves +y, clock held
    c = pol(obs([0, 0, -6.0, 0.15, 0, 0]))
    assert c.offset[1] > 0 and abs(c.offset[0]) < 1e-12 and c.rate == 0.0
    assert c.offset[2] > 0  # pressing 6 N harder than the demonstrations: lift
    # bearing at +x (M_y = -x F_z > 0): the tool moves -x
    c = servo()(obs([0, 0, 0.0, 0, 0.15, 0]))
    assert c.offset[0] < 0 and abs(c.offset[1]) < 1e-12 and c.rate == 1.0  # no press: the clock runs
    assert [e["event"] for e in pol.events] == ["excess", "hold"]


def test_inside_the_hole_the_tool_gives_way_to_the_walls_push():
    # a box pushed against the +y wall at z_c = 5 mm: F_y > 0 on {R}, M_x = -z_c F_y, so the moment about
    # the rim's centre is (h - z_c) F_y > 0, which the rim's law answers by moving further +y
    f = 3.0
    wall = [0, f, 0, -0.005 * f, 0, 0]
    assert servo()(obs(wall)).offset[1] > 0  # the rim's law, were the box above the hole
    c = servo()(obs(wall, z=0.005))
    assert c.offset[1] < 0 and abs(c.offset[0]) < 1e-12
    c = servo()(obs([-f, 0, 0, 0, -0.005 * f, 0], z=0.005))  # the -x wall: the tool moves +x
    assert c.offset[0] > 0 and abs(c.offset[1]) < 1e-12
    # the inside begins inside_depth_mm below the chamfer's foot: 25 - 3 - 10 = 12 mm by default
    assert servo()(obs(wall, z=0.0125)).offset[1] > 0 and servo()(obs(wall, z=0.0115)).offset[1] < 0
    assert servo(inside_depth_mm=7.0)(obs(wall, z=0.0145)).offset[1] < 0
    # it follows the task: with a 10 mm wall it is half way down from the foot (3.5 mm), not 12 mm up
    low = ctx()
    low.task = TaskConfig(wall_height=0.010)
    assert servo(low)(obs(wall, z=0.005)).offset[1] > 0 and servo(low)(obs(wall, z=0.003)).offset[1] < 0


def test_the_dead_band_and_the_demonstrations_mean_decide_what_is_an_error():
    # the demonstrations press 3 N here: the same press is no error, none inside the dead band either
    mean = np.zeros((len(T), 6))
    mean[:, 2] = -3.0
    assert not np.any(servo(ctx(mean))(obs([0, 0, -3.0, 0, 0, 0])).offset)
    assert not np.any(servo()(obs([0.15, -0.15, 0.15, 0.007, -0.007, 0.007])).offset)  # within 2 sigma (Mahalanobis)
    # a lighter press than the demonstrations pushes the tool down; the clock keeps running
    c = servo(ctx(mean))(obs([0, 0, -1.0, 0, 0, 0]))
    assert c.offset[2] < 0 and c.rate == 1.0
    # the lift is bounded so that the lateral share of the runner's bound stays
    off = np.zeros(6)
    pol = servo(max_lift_mm=2.0)
    for _ in range(100):
        off = pol(obs([0, 0, -20.0, 0, 0, 0], offset=off)).offset
    assert off[2] == pytest.approx(0.002)


def test_nothing_acts_without_the_box_in_hand_or_without_demonstration_wrenches():
    press = [0, 0, -10.0, 0.3, 0.3, 0]
    c = servo()(obs(press, grasped=False))
    assert not np.any(c.offset) and c.rate == 1.0
    c = servo(ctx(cov=False))(obs(press))  # a mean without covariance: the floor is the spread
    assert c.offset[1] > 0 and c.rate == 0.0
    no = ctx()
    no.wrench_mean = no.wrench_t = None
    c = servo(no)(obs(press))
    assert not np.any(c.offset) and c.rate == 1.0


def test_the_hold_ends_before_the_trials_room_is_spent():
    pol = servo(extra_s=1.0, hold_margin_s=0.25)
    assert pol(obs([0, 0, -10.0, 0, 0, 0], t=5.7, tau=5.0)).rate == 0.0
    assert pol(obs([0, 0, -10.0, 0, 0, 0], t=5.8, tau=5.0)).rate == 1.0


def test_bad_gains_are_refused_in_one_line():
    with pytest.raises(ConfigError, match="gain_moment"):
        api.compose(["adaptation=wrench_servo", "adaptation.gain_moment=-1"])


def test_friction_in_the_rims_plane_is_no_offset():
    # the rim drags a sliding box along -y at the rim's height h: M_x = -h F_y, no bearing moment
    h = TaskConfig().wall_height
    c = servo()(obs([0, 1.0, -0.0, -h * 1.0, 0, 0]))
    assert abs(c.offset[1]) < 1e-9
    c = servo()(obs([0, 1.0, -6.0, -h * 1.0 + 0.15, 0, 0]))  # the same drag on a box bearing at -y
    assert c.offset[1] > 0


@pytest.fixture(scope="module")
def scripted():
    return scripted_task(TASK, ROBOT, time_scale=0.5, rate=50.0)


def _plan(placement, adaptation=None, demo=None):
    plan = make_plan(placement, replay=ReplayConfig(workers=1, settle_s=0.5 + (1.0 if adaptation else 0.0)))
    plan = dataclasses.replace(plan, adaptation=adaptation)  # the section validated, as the stage's
    plan.T_R_S_est, plan.demo_wrench = placement.T_R_S, demo
    return plan


def test_in_the_simulation_a_press_the_demonstrations_never_made_holds_the_clock_and_lifts(scripted):
    placement, _ = scripted
    # demonstrations that never pressed: any press of the scripted insertion is an excess
    demo = {
        "t": placement.t,
        "mean": np.zeros((len(placement.t), 6)),
        "cov": np.tile(np.diag([0.3, 0.3, 0.3, 0.02, 0.02, 0.02]) ** 2, (len(placement.t), 1, 1)),
    }
    none = run_trials(_plan(placement), np.zeros((1, 3)), workers=1)[0]
    ws = run_trials(_plan(placement, {"name": "wrench_servo", "extra_s": 1.0}, demo), np.zeros((1, 3)), workers=1)[0]
    log = ws.adaptation
    events = [e["event"] for e in log["events"]]
    assert events[:2] == ["excess", "hold"]
    # the excess comes once the box touches the receptacle, not in free air
    t_touch = none.t[np.argmax(np.abs(none.wrench[:, 2]) > 1.0)]
    assert log["events"][0]["t"] >= t_touch - 0.05
    held = log["t"] - log["tau"]
    assert 0.1 < held.max() <= 1.0 - 0.5 + 0.011  # the hold ends with room left (hold_margin_s)
    assert 0.0005 < log["offset"][:, 2].max() <= 0.003 + 1e-12  # it lifts, max_lift_mm at most
    # after the landing's impact it presses the receptacle far less than the plan does
    w = (none.t > t_touch + 0.2) & (none.t < t_touch + 2.5)
    assert np.abs(ws.wrench[: len(w)][w, 2]).mean() < 0.5 * np.abs(none.wrench[w, 2]).mean()
    assert ws.success and none.success
