"""Dataset: the R_ref chart near 180 deg, unwrapping, exclusion of invalid samples, input errors."""

import dataclasses

import numpy as np
import pytest

from lfd.errors import InputError
from lfd.geometry import so3_angle, so3_exp, so3_log
from lfd.stats.dataset import FEATURES, build_demos, unwrap_rotvec
from lfd.testing.stats import R_DOWN, synthetic_trajectories


def test_features_and_shapes(trials):
    demos = build_demos(trials)
    assert FEATURES == ("t", "px", "py", "pz", "rx", "ry", "rz", "d")
    assert demos.xi.shape == (4 * 600, 8)
    assert demos.duration == pytest.approx(25.0)
    tq = demos.query_times(100.0)
    assert tq[0] == 0 and tq[-1] == pytest.approx(25.0) and len(tq) == 2501


def test_gripper_pointing_down_is_near_the_chart_centre(trials):
    """R ~ diag(1,-1,-1) is 180 deg from {R}: log(R) is at its singularity, log(R_ref^T R) is not."""
    assert np.rad2deg(so3_angle(trials[0].R_R_G[0])) > 170
    demos = build_demos(trials)
    assert np.rad2deg(so3_angle(demos.R_ref.T @ R_DOWN)) < 15  # the Karcher mean points down too
    r = np.concatenate([y[:, 3:6] for y in demos.y])
    assert np.rad2deg(np.linalg.norm(r, axis=1).max()) < 30
    # the chart reproduces every rotation exactly
    R = demos.R_ref @ so3_exp(demos.y[0][:, 3:6])
    assert np.rad2deg(so3_angle(np.swapaxes(R, 1, 2) @ trials[0].R_R_G).max()) < 1e-9


def test_naive_log_average_fails_near_pi_and_chart_does_not():
    """The known pitfall: averaging log(R) of noisy rotations near 179 deg."""
    rng = np.random.default_rng(0)
    R_true = so3_exp(np.array([np.deg2rad(179.0), 0, 0]))
    R = R_true @ so3_exp(np.deg2rad(2.0) * rng.standard_normal((400, 3)))
    naive = so3_exp(so3_log(R).mean(0))
    assert np.rad2deg(so3_angle(naive.T @ R_true)) > 30
    t = np.linspace(0, 4, 400)
    traj = synthetic_trajectories(1, 400, rng=0)[0]
    traj = dataclasses.replace(traj, t=t, R_R_G=R)
    demos = build_demos([traj])
    chart_mean = demos.R_ref @ so3_exp(demos.y[0][:, 3:6].mean(0))
    assert np.rad2deg(so3_angle(chart_mean.T @ R_true)) < 0.5


def test_unwrap_rotvec_continuous_through_pi():
    """A rotation about z sweeping 0 -> 1.8 pi: log() jumps at pi, the unwrapped vector does not."""
    ang = np.linspace(0, 1.8 * np.pi, 500)
    r = np.stack([np.zeros_like(ang), np.zeros_like(ang), ang], 1)
    R = so3_exp(r)
    raw = so3_log(R)
    assert np.abs(np.diff(raw, axis=0)).max() > 3  # the principal log jumps
    un = unwrap_rotvec(raw)
    np.testing.assert_allclose(un, r, atol=1e-9)
    # same for a generic axis with noise; exp(unwrapped) still reproduces R
    rng = np.random.default_rng(0)
    ax = np.array([0.3, -0.5, 0.8]) / np.linalg.norm([0.3, -0.5, 0.8])
    R2 = so3_exp(ang[:, None] * ax) @ so3_exp(1e-3 * rng.standard_normal((500, 3)))
    un2 = unwrap_rotvec(so3_log(R2))
    assert np.abs(np.diff(un2, axis=0)).max() < 0.05
    np.testing.assert_allclose(so3_exp(un2), R2, atol=1e-9)


def test_large_rotation_trial_stays_continuous_in_chart():
    """Trials whose yaw travels ~ +-130 deg around the mean: r never jumps."""
    tr = synthetic_trajectories(2, 800, rng=0, yaw_amplitude=8.0)  # 0.3 rad * 8 = 137 deg of yaw
    demos = build_demos(tr, reference="first")
    for y in demos.y:
        assert np.abs(np.diff(y[:, 3:6], axis=0)).max() < 0.1


def test_invalid_samples_are_excluded():
    tr = synthetic_trajectories(2, 500, rng=0, invalid_gap=True)
    demos = build_demos(tr)
    assert len(demos.t[0]) == 460 and len(demos.t[1]) == 500
    assert np.abs(demos.xi[:, 1:4]).max() < 1.0  # the garbage (10 m) is gone
    assert demos.t_gaps[0].shape == (1, 2)
    Y = demos.resample(demos.query_times(10.0))
    g0, g1 = demos.t_gaps[0][0]
    tq = demos.query_times(10.0)
    inside = (tq > g0) & (tq < g1)
    assert inside.any() and np.all(np.isnan(Y[0, inside])) and np.all(np.isfinite(Y[1]))


def test_bad_inputs_name_the_field(trials):
    with pytest.raises(InputError, match="empty list"):
        build_demos([])
    bad = dataclasses.replace(trials[0], d_G=trials[0].d_G[:-1])
    with pytest.raises(InputError, match=r"trajectories\[0\].*d_G.*shape"):
        build_demos([bad])
    p = trials[1].p_R_G.copy()
    p[5] = np.nan
    with pytest.raises(InputError, match=r"trajectories\[1\].*p_R_G.*NaN"):
        build_demos([trials[0], dataclasses.replace(trials[1], p_R_G=p)])
    with pytest.raises(InputError, match="valid samples"):
        build_demos([dataclasses.replace(trials[0], valid=np.zeros(600, bool))])
    with pytest.raises(InputError, match="increasing"):
        build_demos([dataclasses.replace(trials[0], t=trials[0].t[::-1].copy())])


def test_alignment_options():
    tr = synthetic_trajectories(3, 600, rng=4, pace_jitter=0.15, pos_noise=1e-4)
    none = build_demos(tr, align="none")
    phase = build_demos(tr, align="phase")
    dtw = build_demos(tr, align="dtw")
    durs = [t[-1] for t in phase.t]
    np.testing.assert_allclose(durs, np.mean([t[-1] for t in none.t]))
    assert all(np.all(np.diff(t) >= 0) for t in dtw.t)

    def spread(d):
        Y = d.resample(d.query_times(20.0))
        return float(np.nanmean(np.linalg.norm(Y[..., :3] - np.nanmean(Y[..., :3], 0), axis=-1)))

    assert spread(dtw) < 0.5 * spread(none)  # DTW undoes the different paces
    assert spread(phase) < spread(none)
    # the wrench is carried along with the same time map
    assert dtw.wrench_t[0][-1] == pytest.approx(dtw.t[0][-1], abs=0.05)
