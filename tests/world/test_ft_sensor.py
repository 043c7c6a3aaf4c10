"""The F/T sensor model both sides use: filter, sampling, bias, drift, noise, quantisation, tare."""

import numpy as np
import pytest

from lfd.world import ft_sensor as FT


def _signal(f_hz, amp=1.0, dur=2.0):
    t = np.arange(int(dur * 1000) + 1) / 1000.0
    x = np.zeros((len(t), 6))
    x[:, 2] = amp * np.sin(2 * np.pi * f_hz * t)
    return t, x


def test_anti_aliasing_filter_passes_the_task_band_and_cuts_above_the_cutoff():
    cfg = FT.FTSensorConfig()
    for f, lo, hi in ((5.0, 0.99, 1.01), (400.0, 0.0, 0.35)):
        t, x = _signal(f)
        y = FT.lowpass(t, x, cfg)
        gain = y[1000:, 2].std() / x[1000:, 2].std()
        assert lo <= gain <= hi, (f, gain)
    with pytest.raises(ValueError, match="filter_hz"):
        FT.lowpass(*_signal(5.0), FT.FTSensorConfig(filter_hz=600))


def test_noise_bias_drift_quantisation_and_tare():
    cfg = FT.FTSensorConfig()
    t = np.arange(20001) / 1000.0
    x = np.full((len(t), 6), 3.0)  # a constant reading (the receptacle's weight)
    ts = FT.sample_times(20.0, cfg)
    assert len(ts) == 20001 and ts[1] - ts[0] == pytest.approx(1e-3)
    raw, drawn = FT.sense(t, x, ts, cfg, np.random.default_rng(0))
    for k, step in ((2, cfg.resolution_force), (5, cfg.resolution_torque)):
        n = raw[:, k] / step
        assert np.allclose(n, np.round(n), atol=1e-6)
    w, zero = FT.tare(ts, raw, cfg.tare_s)
    assert np.abs(w[ts < cfg.tare_s].mean(0)).max() < 1e-12
    np.testing.assert_allclose(zero, 3.0 + drawn["bias"], atol=0.02)
    # what is left after the tare: noise + quantisation around a drift of -drift * t
    resid = w + drawn["drift_per_s"] * (ts - ts[0])[:, None]
    expect = np.hypot(cfg.noise_force, cfg.resolution_force / np.sqrt(12))
    assert resid[:, :3].std(0) == pytest.approx([expect] * 3, rel=0.1)
    # the same seed, the same sensor
    raw2, _ = FT.sense(t, x, ts, cfg, np.random.default_rng(0))
    np.testing.assert_array_equal(raw, raw2)


def test_box_average_is_the_mean_over_the_window():
    t = np.arange(1001) / 1000.0
    y = np.stack([t] * 6, 1)
    tq = np.array([0.1, 0.5])
    out = FT.box_average(t, y, tq, 0.01)
    np.testing.assert_allclose(out[:, 0], tq, atol=1e-12)  # a ramp's mean over a symmetric window is its centre
    noisy = np.random.default_rng(1).standard_normal((1001, 6))
    assert FT.box_average(t, noisy, np.linspace(0.1, 0.9, 81), 0.01).std() < 0.45  # ~1/sqrt(11)


def test_the_section_is_registered_and_described():
    from lfd.registry import sections

    assert sections()["ft_sensor"] is FT.FTSensorConfig
    d = FT.describe(FT.FTSensorConfig())
    assert "1000 Hz" in d["model"] and d["filter_hz"] == 200.0
