"""Success-rate interval and haptic-mismatch metrics."""

import numpy as np
import pytest

from lfd.analysis.haptics import auc, haptic_mismatch, plot_wrench_band, resample, wilson_interval, wrench_rmse


def test_wilson_known_values():
    from scipy.stats import binomtest

    for k, n in ((0, 30), (7, 30), (29, 30), (3, 8)):
        ref = binomtest(k, n).proportion_ci(method="wilson")
        np.testing.assert_allclose(wilson_interval(k, n), (ref.low, ref.high), atol=1e-12)
    lo, hi = wilson_interval(15, 30)
    assert lo == pytest.approx(0.3315, abs=1e-4) and hi == pytest.approx(0.6685, abs=1e-4)
    lo, hi = wilson_interval(30, 30)
    assert hi == 1.0 and lo == pytest.approx(0.8865, abs=1e-4)
    assert wilson_interval(0, 30)[0] == 0.0
    with pytest.raises(ValueError):
        wilson_interval(5, 3)


def test_auc():
    assert auc([3, 4, 5, 1, 2], [1, 1, 1, 0, 0]) == 1.0
    assert auc([1, 2, 3, 4], [1, 1, 0, 0]) == 0.0
    assert auc([1, 1, 1, 1], [1, 0, 1, 0]) == 0.5
    assert np.isnan(auc([1, 2], [1, 1]))


def test_resample_and_rmse():
    t = np.linspace(0, 1, 11)
    x = np.stack([t, 2 * t], 1)[None]
    y = resample(t, x, np.array([0.05, 0.5, 2.0]))
    np.testing.assert_allclose(y[0], [[0.05, 0.1], [0.5, 1.0], [1.0, 2.0]])
    W = np.zeros((2, 5, 6))
    W[1, :, 2] = 3.0
    np.testing.assert_allclose(wrench_rmse(W, np.zeros((5, 6)))[:, 2], [0, 3])


def test_mismatch_and_figure(tmp_path):
    t = np.linspace(0, 10, 101)
    demo = np.zeros((101, 6))
    demo[:, 5] = 0.2 * np.sin(t)
    rep = np.repeat(demo[None], 4, 0).copy()
    rep[2:, :, 5] *= 3  # the failures twist harder
    success = np.array([True, True, False, False])
    hm = haptic_mismatch(t, demo, t, rep, success)
    assert hm["auc_peak_tau_z"] == 0.0  # here the failures twist harder
    assert hm["rmse"][0].max() == pytest.approx(0.0) and hm["rmse"][2, 5] > 0.2
    assert set(hm["force_rmse_N"]) == {"x", "y", "z"}
    p = plot_wrench_band(tmp_path / "w.png", t, demo, np.tile(np.eye(6) * 0.01, (101, 1, 1)), t, rep, success)
    assert (tmp_path / "w.png").stat().st_size > 10_000 and p.endswith("w.png")
