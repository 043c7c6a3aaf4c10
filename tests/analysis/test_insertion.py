"""Per-trial insertion metrics of the replay: when the box is seated for good, the peak contact force at
{R}, the wrench mismatch after DTW; on hand-made logs and on real MuJoCo trials through the summary."""

import numpy as np
import pytest

from lfd.analysis.haptics import haptic_mismatch
from lfd.analysis.insertion import dtw_rmse, insertion_metrics, peak_force, seat_index, seat_times
from lfd.geometry import matrix_to_quat, rot_x
from lfd.sim.adapter import grasp_window
from lfd.sim.pool import run_trials
from lfd.sim.success import seated_checks, seated_poses
from lfd.stages.replay_summary import collect, summarize
from lfd.world.task import TaskConfig
from tests.sim.test_replay_trials import make_plan

CRIT = TaskConfig()  # the task holds the success test


def _poses(z_mm, tilt_deg=None):
    """(T, 7) box poses at the origin of {R}, at heights z_mm (T,) and tilts about x."""
    z = np.asarray(z_mm, float) * 1e-3
    tilt = np.zeros_like(z) if tilt_deg is None else np.asarray(tilt_deg, float)
    q = matrix_to_quat(rot_x(np.deg2rad(tilt)), "wxyz")
    return np.concatenate([np.zeros((len(z), 2)), z[:, None], q], axis=1)


def test_the_seat_time_is_when_the_box_is_seated_for_good():
    T = 10
    up = np.full(T, 20.0)
    settles = up.copy()
    settles[5:] = 0.3  # seated from sample 5 to the end
    bounces = np.zeros(T)
    tilt = np.zeros(T)
    tilt[6:8] = 10.0  # knocked over the tilt tolerance at 6-7, level again at 8
    ends_up = np.zeros(T)
    ends_up[-1] = 5.0  # seated, then lifted at the very end
    box = np.stack([_poses(settles), _poses(bounces, tilt), _poses(ends_up), _poses(np.zeros(T))])
    np.testing.assert_array_equal(seat_index(box, CRIT), [5, 8, -1, 0])
    t = 0.1 * np.arange(T)
    s = seat_times(t, box, CRIT)
    assert s[0] == pytest.approx(0.5) and s[1] == pytest.approx(0.8) and np.isnan(s[2]) and s[3] == 0.0


def test_the_pose_test_is_the_success_tests():
    rng = np.random.default_rng(3)
    p = rng.normal(0, 0.002, (200, 3))
    R = rot_x(rng.normal(0, np.deg2rad(3), 200))
    vec = seated_poses(p, R, CRIT)
    one = [seated_checks(p[i], R[i], False, CRIT)["success"] for i in range(200)]
    assert 20 < vec.sum() < 180 and vec.tolist() == one


def test_peak_force_is_the_largest_magnitude_not_one_axis():
    W = np.zeros((2, 5, 6))
    W[0, 2, :3] = [3.0, 4.0, 0.0]  # |F| = 5 N, no axis above 4
    W[1, :, 2] = -2.0
    W[1, 3, 5] = 9.0  # a torque is not a force
    np.testing.assert_allclose(peak_force(W), [5.0, 2.0])


def test_dtw_compares_a_late_trial_phase_for_phase():
    t = np.linspace(0, 10, 501)
    bump = lambda c: np.exp(-(((t - c) / 0.4) ** 2))  # noqa: E731
    W_demo = np.zeros((len(t), 6))
    W_demo[:, 2] = -10 * bump(5.0)
    W = np.zeros((2, len(t), 6))
    W[0] = W_demo
    W[1, :, 2] = -10 * bump(6.0)  # the same press, 1 s late (a held clock)
    dtw = dtw_rmse(t, W_demo, t, W)
    clock = haptic_mismatch(t, W_demo, t, W, np.ones(2, bool))["rmse"]
    assert dtw[0, 2] < 1e-9 and clock[1, 2] > 2.0
    assert dtw[1, 2] < 0.2 * clock[1, 2]  # aligned, the late press matches the demonstration's
    np.testing.assert_allclose(dtw[:, [0, 1, 3, 4, 5]], 0.0, atol=1e-12)


def test_metrics_are_relative_to_the_reference_release():
    T = 10
    t = 0.1 * np.arange(T)
    z = np.full(T, 20.0)
    z[6:] = 0.0
    box = np.stack([_poses(z), _poses(np.full(T, 20.0))])
    W = np.zeros((2, T, 6))
    W[:, 4, 2] = [-12.0, -30.0]
    trials, s = insertion_metrics(t, box, W, [True, False], [0, 3], CRIT, t_release=0.4)
    assert trials[0]["time_to_seat_s"] == pytest.approx(0.2) and trials[0]["seated_at_s"] == pytest.approx(0.6)
    assert trials[1]["time_to_seat_s"] is None and trials[1]["peak_force_N"] == 30.0
    assert "wrench_rmse_dtw" not in trials[0] and s["wrench_rmse_dtw_force_N"] is None
    assert s["seated_for_good"] == 1 and s["time_to_seat_s"]["n"] == 1
    assert s["peak_force_N"]["estimate"] == pytest.approx(21.0) and s["peak_force_N_max"] == 30.0
    assert s["interventions"]["estimate"] == pytest.approx(1.5)


@pytest.fixture(scope="module")
def scripted():
    from lfd.testing.replay import scripted_task
    from tests.sim.test_replay_trials import ROBOT, TASK

    return scripted_task(TASK, ROBOT, time_scale=0.5, rate=50.0)


def test_replay_summary_times_a_seated_trial_and_not_a_rim_landing(scripted):
    placement, _ = scripted
    plan = make_plan(placement)
    results = run_trials(plan, np.array([[0.0, 0.0, 0.0], [0.0, 0.009, 0.0]]), workers=1)
    rep = collect(results)
    t_grasp, t_release = grasp_window(plan)
    summary, _ = summarize(results, rep, None, 1.0, {}, {}, crit=plan.task, t_release=t_release)
    seated, rim = summary["trials"]
    assert seated["success"] and not rim["success"]
    # this script presses the box in and twists it before it opens the gripper: seated while still held
    assert t_grasp < seated["seated_at_s"] < t_release and seated["time_to_seat_s"] < 0
    assert seated["seated_at_s"] - seated["time_to_seat_s"] == pytest.approx(t_release)
    assert rim["time_to_seat_s"] is None and rim["seated_at_s"] is None
    # on the rim the arm presses the box down: harder than the seated box ever pushes on {R}
    assert rim["peak_force_N"] > seated["peak_force_N"] > plan.task.box_mass * 9.81 * 0.9
    ins = summary["insertion"]
    assert ins["seated_for_good"] == 1 and ins["reference_release_s"] == t_release
    assert ins["peak_force_N_max"] == rim["peak_force_N"]
