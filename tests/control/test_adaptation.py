"""The online adaptation hook (kind ``adaptation``): what a policy sees, what its command does to the trial."""

import copy
import dataclasses

import numpy as np
import pytest

from lfd import registry
from lfd.control.adaptation import Adaptation, AdaptationParams, Command
from lfd.errors import ConfigError
from lfd.kinematics.robot import RobotModel
from lfd.sim import adapter as adapter_mod
from lfd.sim.config import ReplayConfig
from lfd.sim.pool import run_trials
from lfd.stages.replay_summary import collect
from lfd.testing.replay import scripted_task
from lfd.world import ft_sensor as FT
from tests.sim.test_replay_trials import ROBOT, TASK, make_plan

SEATED = np.zeros((1, 3))


class ShiftParams(AdaptationParams):
    dx_mm: float = 3.0


class Shift(Adaptation):
    """A constant correction along x of {R} from the start; records what it saw."""

    def reset(self, ctx):
        super().reset(ctx)
        self.seen = []

    def __call__(self, obs):
        self.seen.append(copy.deepcopy(obs))
        return Command(offset=np.array([self.params.dx_mm * 1e-3, 0, 0, 0, 0, 0]))


class Hold(Adaptation):
    """Holds the reference's clock for 0.5 s once the reference is 1 s in."""

    def __call__(self, obs):
        hold = obs.tau >= self.ctx.t_ref[0] + 1.0 and obs.t - obs.tau < 0.5 - 1e-9
        if hold and self.state != "holding":
            self.state = "holding"
            self.event(obs, "hold")
        elif not hold:
            self.state = "running"
        return Command(offset=obs.offset, rate=0.0 if hold else 1.0)


class HoldEarly(Hold):
    """The same hold, called only in the first 2 s of the reference (a finite window)."""

    def window(self):
        return -np.inf, self.ctx.t_ref[0] + 2.0


class Blink(Shift):
    """The correction in odd seconds of the trial only: the posture moves on between corrections."""

    def __call__(self, obs):
        on = int(obs.t) % 2 == 1
        return Command(offset=np.array([self.params.dx_mm * 1e-3 if on else 0.0, 0, 0, 0, 0, 0]))


class ShiftEarly(Shift):
    def window(self):
        return -np.inf, self.ctx.t_ref[0] + 2.0


@pytest.fixture
def policies():
    """Test policies registered for the test only (the registry is global)."""
    registry.register("adaptation", "shift", params=ShiftParams)(Shift)
    registry.register("adaptation", "hold", params=AdaptationParams)(Hold)
    registry.register("adaptation", "hold_early", params=AdaptationParams)(HoldEarly)
    registry.register("adaptation", "shift_early", params=ShiftParams)(ShiftEarly)
    registry.register("adaptation", "blink", params=ShiftParams)(Blink)
    yield
    for name in ("shift", "hold", "hold_early", "shift_early", "blink"):
        registry._REGISTRY["adaptation"].pop(name)


@pytest.fixture(scope="module")
def scripted():
    return scripted_task(TASK, ROBOT, time_scale=0.5, rate=50.0)


def test_a_policy_without_the_shared_params_is_refused_in_one_line():
    with pytest.raises(ConfigError, match="adaptation 'bare'.*must extend lfd.control.adaptation.AdaptationParams"):
        registry.register("adaptation", "bare")(Hold)  # refused when it registers, before any trial
    assert "bare" not in registry.entries("adaptation")


def _plan(placement, adaptation=None, engine="python", extra_s=0.0, room_s=0.0):
    """extra_s: the room added to the settle; room_s: how much of it the trial may leave unused."""
    plan = make_plan(placement, replay=ReplayConfig(workers=1, settle_s=0.5 + extra_s, engine=engine))
    plan = dataclasses.replace(plan, adaptation=adaptation)  # the section validated, as the stage's
    plan.T_R_S_est = placement.T_R_S
    plan.adapt_room_s = room_s
    return plan


@pytest.mark.parametrize("rate_hz", [1000.0, 960.0])  # on every other physics sample; between them
def test_stream_gives_the_offline_sensor_numbers(rate_hz):
    cfg = FT.FTSensorConfig(rate_hz=rate_hz)
    dt, n = 0.0005, 4000
    t = np.arange(n) * dt
    x = np.random.default_rng(1).normal(size=(n, 6)) + 5 * np.sin(20 * t)[:, None]
    ts = FT.sample_times(t[-1] - t[0], cfg, t[0])
    rng = np.random.default_rng(3)
    stream = FT.Stream(t[0], t[-1] - t[0], dt, cfg, copy.deepcopy(rng))
    raw, _ = FT.sense(t, x, ts, cfg, rng)
    w, _ = FT.tare(ts, raw, cfg.tare_s)
    got = [stream.push(x[k : k + 17]) for k in range(0, n, 17)]
    assert all(len(g[0]) == 0 for g in got[: int(cfg.tare_s / dt) // 17 - 1])  # nothing before the tare is known
    np.testing.assert_array_equal(np.concatenate([g[0] for g in got]), ts)
    np.testing.assert_allclose(np.concatenate([g[1] for g in got]), w, atol=1e-12)


def test_none_installs_nothing(scripted):
    placement, _ = scripted
    a = run_trials(_plan(placement), SEATED, workers=1)[0]
    b = run_trials(_plan(placement, {"name": "none"}), SEATED, workers=1)[0]
    assert b.adaptation is None
    np.testing.assert_array_equal(a.q, b.q)
    np.testing.assert_array_equal(a.wrench, b.wrench)


@pytest.mark.parametrize("engine", ["python", "native"])
def test_a_correction_moves_the_tool_in_R(scripted, policies, engine):
    placement, _ = scripted
    base = run_trials(_plan(placement, engine=engine), SEATED, workers=1)[0]
    shifted = run_trials(_plan(placement, {"name": "shift", "dx_mm": 3.0}, engine), SEATED, workers=1)[0]
    model = RobotModel(ROBOT)
    T_R_S = placement.T_R_S
    # carrying the box through the air (no contact): the true tool is 3 mm further along x of {R}
    k = np.searchsorted(base.t, placement.t[0] + 0.55 * (placement.t[-1] - placement.t[0]))
    p0 = (T_R_S @ model.fk(base.q[k : k + 1]).numpy()[0])[:3, 3]
    p1 = (T_R_S @ model.fk(shifted.q[k : k + 1]).numpy()[0])[:3, 3]
    np.testing.assert_allclose(p1 - p0, [0.003, 0.0, 0.0], atol=3e-4)
    log = shifted.adaptation
    assert log["policy"] == "shift" and log["offset"].shape == (len(log["t"]), 6)
    # the runner bounds the change per call (0.5 mm): the 3 mm are reached in 6 calls
    np.testing.assert_allclose(log["offset"][:7, 0] * 1e3, [0.5, 1.0, 1.5, 2.0, 2.5, 3.0, 3.0], atol=1e-12)
    np.testing.assert_allclose(np.diff(log["t"]), 0.01, atol=1e-12)


def test_offsets_are_bounded_whatever_the_policy_asks(scripted, policies):
    placement, _ = scripted
    plan = _plan(placement, {"name": "shift", "dx_mm": 1000.0, "max_offset_mm": 4.0, "max_step_mm": 2.0})
    r = run_trials(plan, SEATED, workers=1)[0]
    mm = np.linalg.norm(r.adaptation["offset"][:, :3], axis=1) * 1e3
    assert mm.max() == pytest.approx(4.0) and np.diff(mm).max() <= 2.0 + 1e-9


def test_the_policy_sees_the_trials_sensor_late_by_its_latency(scripted, policies, monkeypatch):
    placement, _ = scripted
    seen = []
    orig = Shift.reset

    def keep(self, ctx):
        orig(self, ctx)
        seen.append(self)

    monkeypatch.setattr(Shift, "reset", keep)
    r = run_trials(_plan(placement, {"name": "shift", "dx_mm": 0.0, "latency_s": 0.003}), SEATED, workers=1)[0]
    obs = seen[0].seen
    ts = np.concatenate([o.ts for o in obs])
    w = np.concatenate([o.wrench for o in obs])
    assert np.all(np.diff(ts) > 0)
    assert all(len(o.ts) == 0 or o.ts[-1] <= o.t - 0.003 + 1e-9 for o in obs)
    # the same numbers the trial's log is made of (box-averaged onto the 100 Hz log clock)
    inside = (r.t > ts[0] + 0.01) & (r.t < ts[-1] - 0.01)
    np.testing.assert_allclose(FT.box_average(ts, w, r.t[inside], 0.01), r.wrench[inside], atol=1e-9)
    # the seated box's weight at the end of the reference, as the trial's sensor says
    assert obs[-1].grasped is False and obs[0].grasped is False


@pytest.mark.parametrize("engine", ["python", "native"])
def test_a_held_clock_delays_the_release_and_the_trial_still_seats(scripted, policies, engine):
    placement, _ = scripted
    base = run_trials(_plan(placement, engine=engine), SEATED, workers=1)[0]
    held = run_trials(_plan(placement, {"name": "hold"}, engine, extra_s=0.6), SEATED, workers=1)[0]
    log = held.adaptation
    assert base.success and held.success
    assert log["t"][-1] - log["tau"][-1] == pytest.approx(0.5, abs=0.011)
    assert [e["event"] for e in log["events"]] == ["hold"]
    # the whole motion comes 0.5 s later: the joints at t + 0.5 are where the plain run's were at t
    k = np.searchsorted(base.t, placement.t[0] + 3.0)
    np.testing.assert_allclose(held.q[k + 50], base.q[k], atol=2e-3)


@pytest.mark.parametrize("engine", ["python", "native"])
def test_an_adapted_trial_runs_only_the_room_its_held_clock_used(scripted, policies, engine):
    placement, _ = scripted
    base = run_trials(_plan(placement, engine=engine), SEATED, workers=1)[0]
    full = run_trials(_plan(placement, {"name": "hold_early"}, engine, extra_s=1.0), SEATED, workers=1)[0]
    held = run_trials(_plan(placement, {"name": "hold_early"}, engine, extra_s=1.0, room_s=1.0), SEATED, workers=1)[0]
    dt = held.sim_s / len(held.adaptation["t"]) / 10  # ten control periods a call
    assert full.sim_s == pytest.approx(base.sim_s + 1.0, abs=1e-9)  # no room to give back: the whole extra
    # the plain trial plus the 0.5 s hold, to the call: the clock ran through the plain trial's settle
    assert held.sim_s == pytest.approx(base.sim_s + 0.5, abs=10 * dt + 1e-9)
    log = held.adaptation
    assert log["t"][-1] - log["tau"][-1] == pytest.approx(0.5, abs=0.011) and held.success
    # ending early only cuts the trial: what it ran is the longer trial's, to the bit
    n = len(held.t)
    assert n < len(full.t)
    np.testing.assert_array_equal(held.q, full.q[:n])
    np.testing.assert_array_equal(held.box_pose, full.box_pose[:n])
    np.testing.assert_array_equal(held.wrench[:-1], full.wrench[: n - 1])  # the last sample's box average is cut
    np.testing.assert_array_equal(log["offset"], full.adaptation["offset"][: len(log["t"])])
    assert held.success == full.success  # judged 0.5 s earlier: the box sat still by then
    # a policy that never holds: the plain trial's length; one called to the end: the whole room
    shifted = run_trials(
        _plan(placement, {"name": "shift_early", "dx_mm": 1.0}, engine, extra_s=1.0, room_s=1.0), SEATED, workers=1
    )[0]
    assert shifted.sim_s == pytest.approx(base.sim_s, abs=1e-9)
    if engine == "python":
        open_ = run_trials(_plan(placement, {"name": "hold"}, engine, extra_s=1.0, room_s=1.0), SEATED, workers=1)[0]
        assert open_.sim_s == pytest.approx(base.sim_s + 1.0, abs=1e-9)
        # the batch: the shorter trial holds its last row to the longer's clock, its clock runs on at full rate
        rep = collect([held, shifted])
        k = len(shifted.t)
        assert (
            rep.q.shape[1] == n
            and np.all(rep.q[1, k:] == shifted.q[-1])
            and np.all(rep.wrench[1, k:] == shifted.wrench[-1])
        )
        np.testing.assert_array_equal(rep.q[0], held.q)
        np.testing.assert_array_equal(rep.t_end, [held.t[-1], shifted.t[-1]])
        m = len(shifted.adaptation["t"])
        np.testing.assert_allclose(np.diff(rep.adapt_tau[1, m - 1 :]), np.diff(rep.adapt_t[m - 1 :]), atol=1e-9)
        assert np.all(rep.adapt_offset[1, m:] == shifted.adaptation["offset"][-1])


def test_the_same_correction_is_reused_only_for_the_same_inputs(scripted, policies, monkeypatch):
    placement, _ = scripted
    orig = adapter_mod.Adapter._joint_correction
    calls = {"reused": 0, "all": 0, "cold": 0}

    def checked(self, q):
        had = self._ik
        dq = orig(self, q)
        calls["all"] += 1
        calls["reused"] += had is not None and dq is had[2]
        if had is None or dq is not had[2]:  # recomputed: one step from the last correction (two from zero at first)
            near = had is not None and np.abs(had[0] - q).max() < adapter_mod._WARM_RAD
            calls["cold"] += had is not None and not near
            np.testing.assert_array_equal(dq, self._gauss_newton(q, had[2] if near else None))
        # reused or warm-started, it puts the model's tool where the offset asks, to a few micrometres
        q0 = q + self.plan.dq_est
        T0, T = self._pose(q0), self._pose(q0 + dq)
        np.testing.assert_allclose(T[:3, 3], T0[:3, 3] + self.R_S_R @ self.offset[:3], atol=3e-6)
        np.testing.assert_allclose(T[:3, :3], T0[:3, :3], atol=1e-5)  # the policy asks no rotation
        return dq

    monkeypatch.setattr(adapter_mod.Adapter, "_joint_correction", checked)
    r = run_trials(_plan(placement, {"name": "shift", "dx_mm": 2.0}), SEATED, workers=1)[0]
    # the reference stands still before it starts and after it ends: those calls reuse; the rest recompute
    assert 0 < calls["reused"] < calls["all"] and r.success and calls["cold"] == 0
    # a correction after a gap in which the arm moved on starts from zero again, and lands as well
    run_trials(_plan(placement, {"name": "blink", "dx_mm": 2.0}), SEATED, workers=1)
    assert calls["cold"] > 0
