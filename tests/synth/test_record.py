"""The lab's view: marker noise, occlusion gaps, label swap, F/T bias/noise/quantisation/tare, one clock."""

from __future__ import annotations

import numpy as np
import pytest

from lfd.geometry import transform_points
from lfd.world.ft_sensor import FTSensorConfig


def _runs(mask_col: np.ndarray) -> list[int]:
    """Lengths of the True runs of a 1-D bool array."""
    d = np.diff(np.concatenate([[0], mask_col.astype(int), [0]]))
    return list(np.flatnonzero(d == -1) - np.flatnonzero(d == 1))


def test_markers_are_the_rigid_layout_at_the_true_pose(world_and_trial):
    world, sim, rec, _ = world_and_trial
    lay = world.layout
    tr = rec.truth
    ig = [rec.labels.index(n) for n in lay.gripper]
    assert np.allclose(
        tr["markers"][:, ig], transform_points(tr["T_W_G"][:, None], lay.gripper_points[None]), atol=1e-6
    )
    ir = [rec.labels.index(n) for n in lay.receptacle]
    assert np.allclose(tr["markers"][:, ir], transform_points(tr["T_W_R"], lay.receptacle_points)[None], atol=1e-12)
    i1, i2 = rec.labels.index(lay.fingers[0]), rec.labels.index(lay.fingers[1])
    d = np.linalg.norm(tr["markers"][:, i1] - tr["markers"][:, i2], axis=-1) - lay.finger_marker_offset
    assert np.allclose(d, tr["d_G"], atol=1e-6)
    assert np.allclose(tr["T_R_G"], np.linalg.inv(tr["T_W_R"]) @ tr["T_W_G"], atol=1e-12)


def test_noise_gaps_and_one_swap(world_and_trial):
    _, _, rec, p = world_and_trial
    tr = rec.truth
    a, b, k0, k1 = tr["swap"]
    assert rec.labels[a] != rec.labels[b] and p.swap_frames[0] <= k1 - k0 <= p.swap_frames[1]
    expect = tr["markers"].copy()
    expect[k0:k1, [a, b]] = expect[k0:k1, [b, a]]
    err = rec.markers - expect
    seen = ~np.isnan(rec.markers[..., 0])
    assert np.nanstd(err) == pytest.approx(p.marker_noise, rel=0.1)
    assert np.abs(np.nanmean(err)) < 1e-5
    assert np.all(seen == ~tr["occluded"])
    lost = 1 - seen.mean()
    assert p.dropout_frac <= lost < p.dropout_frac + p.gap_frames[1] / seen.size + 0.01
    runs = [r for c in range(seen.shape[1]) for r in _runs(~seen[:, c])]
    assert min(runs) >= p.gap_frames[0]  # gaps may merge, so only the lower bound is strict per run
    assert np.median(runs) <= p.gap_frames[1]


def test_one_clock_and_rates(world_and_trial):
    _, _, rec, p = world_and_trial
    s = FTSensorConfig()
    ratio = int(s.rate_hz / p.mocap_hz)
    assert ratio == 8, "the default 125 Hz mocap stores the 1 kHz sensor samples unchanged, 8 a frame"
    assert len(rec.t) == int(p.duration * p.mocap_hz) and len(rec.wrench_t) == ratio * len(rec.t)
    assert rec.t[0] == 0 and rec.wrench_t[0] == 0
    assert np.allclose(rec.wrench_t[::ratio], rec.t)
    assert np.allclose(np.diff(rec.wrench_t), 1 / s.rate_hz)


def test_ft_tare_noise_and_quantisation(world_and_trial):
    _, sim, rec, p = world_and_trial
    s = FTSensorConfig()
    w, tr = rec.wrench, rec.truth
    rest = rec.wrench_t < s.tare_s
    assert np.abs(w[rest].mean(0)).max() < 1e-12, "tared over the first tare_s"
    # the bias is large before the tare and gone after it
    assert np.abs(tr["ft_bias"][:3]).max() > 3 * s.noise_force
    # before any contact (the first 2 s) the filter passes a constant: the error is noise + quantisation
    quiet = rec.wrench_t < 2.0
    err = (w - tr["wrench"])[quiet]
    err -= err.mean(0)
    assert err[:, :3].std() == pytest.approx(np.hypot(s.noise_force, s.resolution_force / np.sqrt(12)), rel=0.15)
    assert err[:, 3:].std() == pytest.approx(np.hypot(s.noise_torque, s.resolution_torque / np.sqrt(12)), rel=0.15)
    # quantised output: every sample differs from the first by a whole number of steps
    for k, step in ((2, s.resolution_force), (5, s.resolution_torque)):
        n = (w[:, k] - w[0, k]) / step
        assert np.allclose(n, np.round(n), atol=1e-6)
    # the true wrench is the tared, sign-flipped support reaction; it is zero before any contact
    assert np.abs(tr["wrench"][rec.wrench_t < 2.0]).max() < 1e-9
