"""The simulated person aims with what they see, reacts late, feels the landing; the twist is optional."""

from __future__ import annotations

import numpy as np
import pytest

from tests.synth.conftest import SHORT, make_ctx, run_demos


def _world(**kw):
    from lfd.synth.params import SyntheticParams
    from lfd.synth.simulate import SynthWorld
    from lfd.world.markers import resolve_layout
    from lfd.world.task import TaskConfig

    return SynthWorld(TaskConfig(), resolve_layout(None), SyntheticParams(duration=8.0, **kw))


def _phase(sim, name):
    i = sim.plan.names.index(name)
    return (sim.t >= sim.plan.t0[i]) & (sim.t < sim.plan.t1[i])


def test_a_larger_visual_error_moves_the_alignment_at_landing_by_that_much():
    """Same trial (same draws), visual error 1 mm vs 3 mm per axis: the box's offset from the hole when
    it lands on the receptacle moves by the difference of the two aims, i.e. by 2 mm x the drawn deviate."""
    seed = [11, 2]
    a = _world(visual_error=0.001, visual_deg=0.0).simulate(np.random.default_rng(seed))
    b = _world(visual_error=0.003, visual_deg=0.0).simulate(np.random.default_rng(seed))
    z = a.aim_R[:2] / 0.001  # the drawn deviates
    assert b.aim_R[:2] == pytest.approx(3 * a.aim_R[:2], abs=1e-12)
    moved = b.align_R[:2] - a.align_R[:2]
    expected = (0.003 - 0.001) * z
    assert np.linalg.norm(expected) > 0.001, "a draw with a visible difference"
    assert np.abs(moved - expected).max() < 0.3e-3
    # each lands where the person aimed, up to the hand's execution error (not at the true hole centre)
    for s in (a, b):
        assert np.abs(s.align_R[:2] - s.aim_R[:2]).max() < 0.4e-3


def _onset(sim, t_from: float) -> float:
    """First time after ``t_from`` the hand target moves sideways (it is held still until the correction)."""
    sel = sim.t >= t_from
    xy = sim.q_target[sel, :2]
    moved = np.linalg.norm(xy - xy[0], axis=1) > 1e-7
    return float(sim.t[sel][np.argmax(moved)])


def test_the_reaction_delay_shifts_the_corrections_onset():
    seed = [11, 5]
    fast = _world(reaction_delay=(0.1, 0.1), tremor=0.0, visual_error=0.002).simulate(np.random.default_rng(seed))
    slow = _world(reaction_delay=(0.3, 0.3), tremor=0.0, visual_error=0.002).simulate(np.random.default_rng(seed))
    assert fast.reaction_delay == 0.1 and slow.reaction_delay == 0.3
    t_look = fast.plan.start("align") + 0.6 * (fast.plan.end("align") - 0.1 - fast.plan.start("align"))
    assert slow.plan.start("align") == pytest.approx(fast.plan.start("align"))
    on_fast, on_slow = _onset(fast, t_look + 1e-3), _onset(slow, t_look + 1e-3)
    assert on_fast == pytest.approx(t_look + 0.1, abs=0.005)
    assert on_slow - on_fast == pytest.approx(0.2, abs=0.005)
    # the later correction still lands the box where it was aimed
    assert np.abs(slow.align_R[:2] - slow.aim_R[:2]).max() < 0.4e-3


def test_without_the_twist_there_is_no_phase_and_no_z_torque_signature():
    seed = [5, 0]
    with_tw = _world(twist=True).simulate(np.random.default_rng(seed))
    without = _world(twist=False).simulate(np.random.default_rng(seed))
    assert "twist" in with_tw.plan.names and "twist" not in without.plan.names
    assert with_tw.inserted and without.inserted

    def seated_hold_peak(sim):  # settle to the end of the opening: where the twist would be
        w = -(sim.ft_reading - sim.ft_rest)
        sel = (sim.t >= sim.plan.start("settle")) & (sim.t < sim.plan.end("open"))
        return np.abs(w[sel, 5]).max()

    assert seated_hold_peak(with_tw) > 0.3
    assert seated_hold_peak(without) < 0.1
    # the time the twist took goes to the final rest: the trial still lasts the same
    assert without.plan.t1[-1] == with_tw.plan.t1[-1] == 8.0


def test_a_felt_landing_on_the_rim_makes_the_person_retry_and_insert():
    """Aimed 6 mm off (beyond clearance + lead-in): without touch the box stays on the rim; feeling it
    rest there, the person lifts off, moves away from the felt contact and gets it in."""
    kw = dict(aim_bias=(0.006, 0.0), visual_error=0.0, visual_deg=0.0)
    blind = _world(haptic_retries=0, **kw).simulate(np.random.default_rng(3))
    feel = _world(**kw).simulate(np.random.default_rng(3))
    assert not blind.inserted and blind.haptic_retries == 0
    assert feel.inserted and feel.haptic_retries >= 1
    assert feel.plan.end("insert") > blind.plan.end("insert"), "the retries take time"
    assert 4.0 < feel.landing_t < blind.plan.end("insert")


def test_default_person_inserts_every_trial_over_seeds():
    world = _world()
    sims = [world.simulate(np.random.default_rng([21, k])) for k in range(5)]
    assert all(s.inserted for s in sims)
    # the visual error is real: the box is not put on the hole's centre
    assert max(np.abs(s.align_R[:2]).max() for s in sims) > 0.8e-3
    assert all(0.15 <= s.reaction_delay <= 0.3 for s in sims)


def test_the_demos_summary_reports_the_person_and_the_phases(tmp_path):
    res = run_demos(make_ctx(tmp_path), {**SHORT, "twist": False})
    s = res.summary
    assert s["twist"] is False and "twist" not in s["phases"] and s["insertion_rate"] == 1.0
    assert s["haptic_corrections"] == sum(k > 0 for k in s["haptic_retries"]) and len(s["haptic_retries"]) == 2
    assert all(v is not None and 0 <= v < 5 for v in s["landing_offset_mm"])
    rec = res.artefacts["recordings"][0]
    names = list(rec.truth["phase_names"])
    assert s["phases"]["insert"][0] == pytest.approx(
        np.mean([r.truth["phase_t0"][names.index("insert")] for r in res.artefacts["recordings"]]), abs=1e-3
    )
    assert all(t < 0.1 for t in s["tau_z_peak_Nm"])  # the seated hold, no twist


@pytest.mark.parametrize(
    "override,match",
    [
        ("demos.reaction_delay=[0.3,0.1]", "reaction_delay"),
        ("demos.visual_error=-0.001", "demos.visual_error"),
        ("demos.twist=maybe", "demos.twist"),
    ],
)
def test_bad_person_values_fail_config_validation(override, match):
    from lfd.composition import compose_checked
    from lfd.errors import ConfigError
    from tests.synth.conftest import _discover

    _discover()
    with pytest.raises(ConfigError, match=match) as e:
        compose_checked(["demos=synthetic", override])
    assert "\n" not in str(e.value)


def test_what_the_person_feels_decides_the_retry():
    """Resting on the +x rim (pressure centre at the rim, no torque about z): move toward -x; turned in
    the lead-in (the box pushes back about z): turn against that torque, no sideways move."""
    world = _world(retry_step=0.003, retry_deg=1.5)

    def felt(w_on_R):  # the sensor's reaction for a wrench the box puts on {R}
        return np.tile(world.ft_rest - np.asarray(w_on_R, float), (20, 1))

    x_rim = world.task.clearance + world.task.box_size / 2 + 0.002
    step = world._felt_step(felt([0, 0, -5.0, 0, x_rim * 5.0, 0.0]))  # M = r x F, F = (0, 0, -5 N) at x_rim
    assert step == pytest.approx([-0.003, 0.0, 0.0], abs=1e-9)
    step = world._felt_step(felt([0, 0, -5.0, 0.004 * -5.0, 0, 0.0]))  # pressing at y = +4 mm
    assert step[1] < -0.0029 and step[2] == 0
    step = world._felt_step(felt([0, 0, -5.0, 0, 0, 0.05]))
    assert step == pytest.approx([0.0, 0.0, -np.radians(1.5)])
    assert not world._felt_step(felt([0, 0, -0.05, 0, 0, 0.05])).any(), "too light a touch to go by"
    # a systematic yaw aiming error shifts the aim by that much
    w = _world(aim_bias_deg=2.0, visual_deg=0.0)
    aim = w._look_error(np.random.default_rng(0)) + w._aim_bias()
    assert np.degrees(aim[2]) == pytest.approx(2.0)


def _index(sim, t: float) -> int:
    """The sample whose step ends at ``t``."""
    return int(np.argmin(np.abs(sim.t - t)))


def test_the_person_aims_the_grasp_at_the_box_they_see_and_carries_with_the_grip_they_feel():
    """Same trial, perfect perception vs a large one (5 mm, 4 deg): the box lies at the same true pose and
    every other draw is the same, the drawn errors come from the demonstration's generator (reproducible),
    the grasp's hand target is the perfect one moved by exactly the seen error (in the box's frame), and the
    carry's hover target is planned with the felt in-hand transform (the true one composed with its error)."""
    from lfd.synth.person import planar_pose
    from lfd.world.hand_held import hand_ctrl, hand_pose

    kw = {"tremor": 0.0, "via_deg": 0.0}
    seed = [5, 1]
    exact = _world(vision_error=0.0, vision_deg=0.0, felt_error=0.0, felt_deg=0.0, **kw)
    noisy = _world(vision_error=0.005, vision_deg=4.0, felt_error=0.005, felt_deg=4.0, **kw)
    a, b = exact.simulate(np.random.default_rng(seed)), noisy.simulate(np.random.default_rng(seed))
    again = noisy.simulate(np.random.default_rng(seed))
    np.testing.assert_array_equal(b.perception.seen, again.perception.seen)
    np.testing.assert_array_equal(b.perception.felt, again.perception.felt)
    assert not a.perception.seen.any() and not a.perception.felt.any()
    assert np.linalg.norm(b.perception.seen[:2]) > 1e-3 and np.linalg.norm(b.perception.felt[:2]) > 1e-3
    np.testing.assert_array_equal(a.box_start_R, b.box_start_R)  # the truth does not move
    assert a.reaction_delay == b.reaction_delay and np.array_equal(a.plan.t0[:4], b.plan.t0[:4])
    p0 = exact.hand.p0
    # the grasp: held from the end of the descent through the close
    k = _index(a, 0.5 * (a.plan.start("close") + a.plan.end("close")))
    T_W_B0 = a.T_W_B[0]
    G_a, G_b = hand_pose(a.q_target[k], p0), hand_pose(b.q_target[k], p0)
    moved = T_W_B0 @ planar_pose(*b.perception.seen) @ np.linalg.inv(T_W_B0) @ G_a
    np.testing.assert_allclose(G_b, moved, atol=1e-9)

    # the carry: the hover target places the box, as felt in the hand, where the person aims it
    def hover_box(sim, world, felt):
        i = _index(sim, sim.plan.end("lift"))
        ff = sim.q_target[i] - hand_ctrl(sim.T_W_G[i], p0)
        T_G_B = np.linalg.inv(sim.T_W_G[i]) @ sim.T_W_B[i] @ planar_pose(*felt)
        j = _index(sim, sim.plan.end("carry"))
        return hand_pose(sim.q_target[j] - ff, p0) @ T_G_B  # the box where the person believes it goes

    ha, hb = hover_box(a, exact, a.perception.felt), hover_box(b, noisy, b.perception.felt)
    hb_true = hover_box(b, noisy, np.zeros(4))  # the box's true in-hand pose used instead
    # both aim the felt box at the same spot (the same look error drawn) ...
    np.testing.assert_allclose(hb[:3, 3], ha[:3, 3], atol=2e-4)
    # ... which is not where the true in-hand transform would have put it
    assert np.linalg.norm(hb_true[:2, 3] - hb[:2, 3]) > 1e-3
