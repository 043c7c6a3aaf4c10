"""The simulated person: the box gets seated, the wrench shows the insertion and the twist, tremor, clearance."""

from __future__ import annotations

import numpy as np
import pytest

from lfd.geometry import se3_inv


def _phase(sim, name):
    i = sim.plan.names.index(name)
    return (sim.t >= sim.plan.t0[i]) & (sim.t < sim.plan.t1[i])


def test_box_ends_seated_and_wrench_shows_insertion_and_twist(world_and_trial):
    world, sim, _, params = world_and_trial
    task = world.task
    assert sim.inserted
    T_R_B = se3_inv(world.T_W_R) @ sim.T_W_B[-1]
    assert abs(T_R_B[2, 3]) < 0.001 and np.abs(T_R_B[:2, 3]).max() <= task.clearance + 1e-4
    w = -(sim.ft_reading - sim.ft_rest)  # on {R} by the box, in {R}
    before = sim.t < world.p.duration * 0.3  # carrying: nothing touches the receptacle
    assert np.abs(w[before]).max() < 1e-9
    ins = _phase(sim, "insert")
    assert w[ins, 2].min() < -1.0, "the box is pressed into the receptacle (force on {R} points down)"
    assert np.abs(w[ins, :2]).max() > 0.2, "lateral contact forces while it slides in"
    tw = _phase(sim, "twist")
    mz = w[tw, 5]
    assert mz.max() > 0.15, "a clear z-torque while the seated box is twisted"
    assert mz.max() > 5 * np.abs(w[_phase(sim, "settle"), 5]).max() or mz.max() > 0.3
    # after letting go the receptacle carries just the box
    end = _phase(sim, "rest_end")
    assert w[end, 2] == pytest.approx(np.full(end.sum(), -task.box_mass * 9.81), abs=0.02)
    # the grasp: closed on the box width, open at the end
    # (the pads hold the square box across its faces; a box the person grasped turned by their perception error
    # stays turned by theta between the pads, which then stand w (cos theta + sin theta) apart, less what the
    # corners sink into the pads)
    carry = _phase(sim, "carry")
    T_G_B = np.linalg.inv(sim.T_W_G[carry]) @ sim.T_W_B[carry]
    theta = np.abs(np.arctan2(T_G_B[:, 1, 0], T_G_B[:, 0, 0]))
    theta = np.minimum(theta % (np.pi / 2), np.pi / 2 - theta % (np.pi / 2))
    across = task.box_size * (np.cos(theta) + np.sin(theta))
    sink = 2e-3 * sim.penetration_by_pair_mm["pad-held"]
    # (between the box's width and its turned width: how far a corner reaches across a pad varies with theta
    # and the pad's size, so the lower bound is the width itself)
    assert np.all(sim.d_G[carry] <= across + 0.1e-3) and np.all(sim.d_G[carry] >= task.box_size - sink - 0.1e-3)
    assert sim.d_G[-1] == pytest.approx(task.gripper.open_width, abs=1e-3)


def test_every_trial_inserted_with_a_twist_torque_over_seeds():
    from lfd.synth.params import SyntheticParams
    from lfd.synth.simulate import SynthWorld
    from lfd.world.markers import resolve_layout
    from lfd.world.task import TaskConfig

    world = SynthWorld(TaskConfig(), resolve_layout(None), SyntheticParams(duration=8.0))
    for k in range(6):
        sim = world.simulate(np.random.default_rng([99, k]))
        assert sim.inserted, f"trial {k} not seated"
        w = -(sim.ft_reading - sim.ft_rest)
        assert w[_phase(sim, "twist"), 5].max() > 0.15


@pytest.mark.parametrize("bias,ok", [(0.002, True), (0.006, False)])
def test_a_few_millimetres_of_aiming_error_decide_success(bias, ok):
    """Default clearance 1 mm/side + 3 mm lead-in: 2 mm off still slides in, 6 mm off lands on the rim."""
    from lfd.synth.params import SyntheticParams
    from lfd.synth.simulate import SynthWorld
    from lfd.world.markers import resolve_layout
    from lfd.world.task import TaskConfig

    p = SyntheticParams(duration=8.0, aim_bias=(bias, 0.0), visual_error=0.0, visual_deg=0.0, haptic_retries=0)
    sim = SynthWorld(TaskConfig(), resolve_layout(None), p).simulate(np.random.default_rng(3))
    assert sim.inserted is ok


def test_tremor_is_sub_millimetre_in_the_8_to_12_hz_band(world_and_trial):
    world, sim, _, _ = world_and_trial
    sel = _phase(sim, "rest_end")
    sel[: np.argmax(sel) + 300] = False  # let the retreat settle
    x = sim.T_W_G[sel, :3, 3]
    x = x - x.mean(0)
    rms = np.sqrt((x**2).mean(0))
    assert np.all(rms < 0.5e-3) and np.all(rms > 0.01e-3)
    f = np.fft.rfftfreq(len(x), world.dt)
    spec = np.abs(np.fft.rfft(x, axis=0)).sum(1)
    assert 7.5 <= f[np.argmax(spec[1:]) + 1] <= 12.5


def test_phase_timing_varies_a_few_percent_between_trials(world_and_trial):
    from lfd.synth.person import plan_phases

    plans = [plan_phases(np.random.default_rng(k), 25.0, 0.03) for k in range(20)]
    ends = np.array([p.t1[:-1] for p in plans])  # all but the final rest
    d = np.diff(np.concatenate([np.zeros((20, 1)), ends], 1), axis=1)
    rel = d.std(0) / d.mean(0)
    assert np.all((rel > 0.01) & (rel < 0.06))
    assert np.all(ends[:, -1] < 25.0) and all(p.t1[-1] == 25.0 for p in plans)
