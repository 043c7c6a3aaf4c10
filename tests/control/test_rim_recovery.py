"""The recovering policies (``rim_recovery``, ``search``) and their landing detector: on a rim of
known geometry (the policy's own logic, call by call) and in the MuJoCo replay of a scripted task."""

import numpy as np
import pytest

from lfd import registry
from lfd.control.adaptation import AdaptContext, Observation
from lfd.control.landing import LandingDetector, LandingParams, centre_of_pressure, seated_height
from lfd.sim.config import ReplayConfig
from lfd.sim.pool import run_trials
from lfd.testing.replay import scripted_task
from lfd.world.task import TaskConfig
from tests.sim.test_replay_trials import ROBOT, TASK, make_plan

Z_SEAT, H_RIM, PERIOD = 0.038, 0.0255, 0.01


def context(task: TaskConfig | None = None) -> AdaptContext:
    """A reference that holds the tool 25.5 mm above its seated height (the box on the rim) until it releases."""
    task = task or TaskConfig()
    t = np.arange(0, 10, PERIOD)
    T = np.tile(np.eye(4), (len(t), 1, 1))
    T[:, 2, 3] = np.where(t >= 5.0, Z_SEAT, Z_SEAT + H_RIM)
    return AdaptContext(
        t_ref=t,
        T_R_E_ref=T,
        d_ref=np.full(len(t), task.box_size),
        t_grasp=1.0,
        t_release=5.0,
        wrench_t=None,
        wrench_mean=None,
        wrench_cov=None,
        task=task,
        period_s=PERIOD,
        sensor_rate_hz=1000.0,
    )


def rim_wrench(edge_y: float, fz: float = -8.0, h: float = 0.025) -> np.ndarray:
    """The wrench on {R} of a press fz on the rim's plane at (0, edge_y): m = p x f."""
    p, f = np.array([0.0, edge_y, h]), np.array([0.0, 0.0, fz])
    return np.r_[f, np.cross(p, f)]


def obs_at(t, tau, z, wrench, offset, grasped=True):
    T = np.eye(4)
    T[2, 3] = z
    ts = np.arange(t - PERIOD, t, 0.001)[:10]
    return Observation(
        t=t,
        tau=tau,
        ts=ts,
        wrench=np.tile(wrench, (len(ts), 1)),
        q=np.zeros(7),
        T_R_E=T,
        T_R_E_ref=context().ref_pose(tau),
        offset=offset,
        grasped=grasped,
    )


def fake_rim(name, in_hand_mm: float, capture_mm: float, seconds: float = 4.0, rim_mm: float = H_RIM * 1e3, **params):
    """Runs policy ``name`` against a rim that carries the box while it is more than capture_mm off the hole
    along y (the tool follows the offset exactly; the box drops in once within the capture). Returns the
    policy, whether the box went in, and the rate of every call."""
    policy = registry.build("adaptation", {"name": name, **params})
    ctx = context()
    policy.reset(ctx)
    offset, tau, t, inside, rates = np.zeros(6), 1.5, 1.5, False, []
    for _ in range(int(seconds / PERIOD)):
        e = in_hand_mm * 1e-3 + offset[1]
        z = Z_SEAT + rim_mm * 1e-3 + max(0.0, offset[2])  # the rim stops the tool from coming lower
        if abs(e) < capture_mm * 1e-3 or inside:
            inside, w, z = True, np.r_[0, 0, -1.0, 0, 0, 0], Z_SEAT + 0.002
        elif offset[2] >= 5e-4:
            w = np.zeros(6)  # lifted off the rim
        else:  # pressed on it: 8 N at the reference's height, less as the tool rises (a stiff rim)
            w = rim_wrench(np.sign(e) * 0.029, fz=-8.0 * (1 - max(0.0, offset[2]) / 5e-4))
        cmd = policy(obs_at(t, tau, z, w, offset.copy()))
        offset = np.asarray(cmd.offset, float).copy()
        rates.append(cmd.rate)
        tau += cmd.rate * PERIOD
        t += PERIOD
    return policy, inside, np.array(rates)


def test_centre_of_pressure_gives_back_where_a_force_acts():
    p, f = np.array([0.012, -0.029, 0.025]), np.array([0.4, -1.1, -9.0])
    np.testing.assert_allclose(centre_of_pressure(f, np.cross(p, f), 0.025), p[:2], atol=1e-12)


def test_seated_height_is_the_reference_where_the_grasp_opens():
    assert seated_height(context()) == pytest.approx(Z_SEAT)


def test_the_detector_wants_a_sustained_press_above_the_rim_with_the_box_in_hand():
    ctx = context()
    det = LandingDetector(LandingParams(confirm_s=0.03), ctx)
    rim, light = rim_wrench(0.029), rim_wrench(0.029, fz=-2.0)
    z = Z_SEAT + H_RIM
    assert [det.update(obs_at(2 + k * PERIOD, 2, z, rim, np.zeros(6))) for k in range(5)] == [False] * 3 + [True] * 2
    det.reset()
    assert not any(det.update(obs_at(2 + k * PERIOD, 2, z, light, np.zeros(6))) for k in range(5))  # the weight only
    assert not any(
        det.update(obs_at(2 + k * PERIOD, 2, Z_SEAT + 0.003, rim, np.zeros(6))) for k in range(5)
    )  # the floor
    assert not any(det.update(obs_at(2 + k * PERIOD, 2, z, rim, np.zeros(6), grasped=False)) for k in range(5))
    assert det.cop()[1] == pytest.approx(0.029)


def test_rim_recovery_steps_away_from_the_loaded_edge_and_comes_back_half_an_overshoot():
    policy, inside, rates = fake_rim("rim_recovery", in_hand_mm=7.0, capture_mm=3.0)
    rims = [e for e in policy.events if e["event"] == "rim"]
    assert inside and len(rims) == 1 and rims[0]["step_mm"] == [0.0, -5.0] and rims[0]["cop_mm"][1] > 0
    assert rates[-1] == 1.0 and rates.min() == 0.0  # the clock was held during the retry and runs again
    policy, inside, _ = fake_rim("rim_recovery", in_hand_mm=3.0, capture_mm=1.5)
    assert inside and [e["step_mm"][1] for e in policy.events if e["event"] == "rim"] == [-5.0, 2.5]


def test_the_first_landing_is_the_rims_height_wherever_the_reference_puts_the_seat():
    # the reference's seated height 4 mm off (its regressor, an uncalibrated robot): the box lands on the flat
    # rim 21.5 mm above it instead of 25.5; that is no edge 2 mm down the chamfer, so the first step is full
    policy, inside, _ = fake_rim("rim_recovery", in_hand_mm=7.0, capture_mm=3.0, rim_mm=21.5)
    rims = [e for e in policy.events if e["event"] == "rim"]
    assert inside and rims[0]["step_mm"] == [0.0, -5.0] and rims[0]["height_mm"] == pytest.approx(21.5, abs=0.01)


def test_rim_recovery_gives_up_after_its_retries():
    policy, inside, rates = fake_rim("rim_recovery", in_hand_mm=7.0, capture_mm=0.0, seconds=8.0, max_retries=2)
    names = [e["event"] for e in policy.events]
    assert not inside and names == ["rim", "rim", "gave_up"]
    assert np.all(rates[-100:] == 1.0)  # the reference runs on
    # the steps stay within the runner's bound together with the lift
    assert np.linalg.norm(policy.target[:3]) <= 0.010 + 1e-9


def test_search_spirals_out_from_the_landing_until_the_box_drops():
    policy, inside, rates = fake_rim("search", in_hand_mm=5.0, capture_mm=3.0, seconds=6.0)
    names = [e["event"] for e in policy.events]
    assert inside and names[:2] == ["rim", "dropped"] and rates[-1] == 1.0
    drop = policy.events[1]
    assert 5.0 - 3.0 <= -drop["offset_mm"][1] and abs(drop["offset_mm"][1]) <= policy.params.max_radius_mm


@pytest.fixture(scope="module")
def scripted():
    return scripted_task(TASK, ROBOT, time_scale=0.5, rate=50.0)


def _trial(placement, adaptation, dy_mm):
    extra = 0.0 if adaptation is None else registry.build("adaptation", adaptation).params.extra_s
    plan = make_plan(placement, replay=ReplayConfig(workers=1, settle_s=0.5 + extra))
    plan.adaptation, plan.T_R_S_est = adaptation, placement.T_R_S
    return run_trials(plan, np.array([[0.0, dy_mm * 1e-3, 0.0]]), workers=1)[0]


def test_a_box_on_the_rim_is_lifted_shifted_and_seated(scripted):
    placement, _ = scripted
    base = _trial(placement, None, 6.0)
    assert not base.success and base.checks["z_mm"] > 5  # the plain replay leaves it on the rim
    r = _trial(placement, {"name": "rim_recovery"}, 6.0)
    assert r.success, r.checks
    rim = r.adaptation["events"][0]
    assert rim["event"] == "rim"
    k = np.searchsorted(r.t, rim["t"])
    # the centre of pressure names the edge the box overhangs; the step goes the other way
    assert np.sign(rim["cop_mm"][1]) == np.sign(r.box_pose[k, 1]) == -np.sign(rim["step_mm"][1])
    assert r.adaptation["t"][-1] - r.adaptation["tau"][-1] > 0.2  # the clock was held while it recovered
    assert -r.wrench[:, 2].min() < -base.wrench[:, 2].min() and -r.wrench[:, 2].min() <= 25.0
    assert r.interventions == 0


def test_search_finds_the_hole_on_the_spiral(scripted):
    placement, _ = scripted
    r = _trial(placement, {"name": "search"}, 6.0)
    assert r.success, r.checks
    names = [e["event"] for e in r.adaptation["events"]]
    assert names[:2] == ["rim", "dropped"]
    # the correction's path while searching: away from the landing point along a growing spiral
    log = r.adaptation
    t0, t1 = (e["t"] for e in log["events"][:2])
    s = (log["t"] > t0) & (log["t"] < t1)
    xy = log["offset"][s, :2] - log["offset"][s][0, :2]
    ang = np.unwrap(np.arctan2(xy[5:, 1], xy[5:, 0]))
    assert abs(ang[-1] - ang[0]) > 2 * np.pi  # more than one turn
    rad = np.linalg.norm(xy, axis=1)
    assert rad[-1] > rad[len(rad) // 4]


def test_the_carried_box_policies_wake_where_the_box_can_reach_the_receptacle():
    task = TaskConfig()
    t = np.arange(0, 10, PERIOD)
    T = np.tile(np.eye(4), (len(t), 1, 1))
    # picked up 0.3 m away at the seated height, carried over at 0.1 m, lowered from t = 6 s to the seat at 8 s
    T[:, 0, 3] = np.interp(t, [0, 2, 4], [-0.3, -0.3, 0.0])
    T[:, 2, 3] = Z_SEAT + np.interp(t, [0, 2, 3, 6, 8], [0.0, 0.0, 0.1, 0.1, 0.0])
    ctx = AdaptContext(
        t_ref=t,
        T_R_E_ref=T,
        d_ref=np.full(len(t), task.box_size),
        t_grasp=1.0,
        t_release=9.0,
        wrench_t=None,
        wrench_mean=None,
        wrench_cov=None,
        task=task,
        period_s=PERIOD,
        sensor_rate_hz=1000.0,
    )
    for name in ("rim_recovery", "search", "wrench_servo"):
        policy = registry.build("adaptation", {"name": name})
        policy.reset(ctx)
        lo, hi = policy.window()
        # 45 mm above the seat (the wall's 25 + 20): 55 mm down from 0.1 m at 50 mm/s, 1.1 s after 6 s
        assert lo == pytest.approx(7.1, abs=PERIOD) and hi == pytest.approx(9.5)
    no_release = AdaptContext(**{**ctx.__dict__, "t_release": None})  # no seated pose to approach: from the grasp
    policy.reset(no_release)
    assert policy.window() == (1.0, np.inf)


def test_a_late_window_gives_the_same_trial_as_one_from_the_grasp(scripted, monkeypatch):
    from lfd.control.adaptation import Adaptation, CarriedPartPolicy

    placement, _ = scripted
    r = _trial(placement, {"name": "rim_recovery"}, 6.0)
    seen = {}
    orig = CarriedPartPolicy.window

    def grasp_only(self):
        seen["late"], seen["grasp"] = orig(self)[0], Adaptation.grasp_window(self)[0]
        return Adaptation.grasp_window(self)

    monkeypatch.setattr(CarriedPartPolicy, "window", grasp_only)
    g = _trial(placement, {"name": "rim_recovery"}, 6.0)
    assert seen["late"] > seen["grasp"] + 1.0  # the approach comes well after the grasp here
    assert r.adaptation["events"] == g.adaptation["events"] and r.success and g.success
    np.testing.assert_array_equal(r.q, g.q)
    np.testing.assert_array_equal(r.adaptation["offset"], g.adaptation["offset"])
