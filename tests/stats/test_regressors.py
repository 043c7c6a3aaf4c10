"""The registered regressors end to end on synthetic trials: Reference, covariance, wrench."""

import dataclasses

import numpy as np
import pytest

import lfd.stats.primitive_regressors  # noqa: F401  (registers promp)
import lfd.stats.regressors  # noqa: F401  (registers gmr, baseline)
from lfd import registry
from lfd.geometry import is_rotation, so3_angle, so3_exp, so3_log, so3_right_jacobian
from lfd.stats.promp import ProMP
from lfd.stats.reference import chart_cov_to_tangent, regress
from lfd.stats.regressors import GMRParams
from lfd.testing.stats import R_DOWN, synthetic_trajectories


@pytest.fixture(scope="module")
def results(trials):
    return {n: regress(registry.build("regressor", {"name": n}), trials, seed=0) for n in ("gmr", "baseline", "promp")}


@pytest.mark.parametrize("name", ["gmr", "baseline", "promp"])
def test_reference_is_well_formed(results, name):
    res = results[name]
    ref = res.reference
    T = len(ref.t)
    assert T == 2501 and ref.t[1] - ref.t[0] == pytest.approx(0.01)
    assert ref.p.shape == (T, 3) and ref.R.shape == (T, 3, 3) and ref.d.shape == (T,) and ref.cov.shape == (T, 7, 7)
    assert np.all(is_rotation(ref.R, 1e-9))
    assert np.rad2deg(so3_angle(R_DOWN.T @ ref.R).max()) < 25  # pointing down all along
    np.testing.assert_allclose(ref.cov, np.swapaxes(ref.cov, 1, 2), atol=1e-15)
    assert np.linalg.eigvalsh(ref.cov).min() > -1e-15
    assert ref.regressor == name
    s = res.summary
    assert s["name"] == name and s["fit_s"] >= 0 and s["predict_s"] >= 0
    for key in ("rmse_vs_demos", "rmse_vs_timewise_mean"):
        assert set(s[key]) == {"pos_mm", "rot_deg", "finger_mm"}
    # the mean is close to the demonstrations' time-wise mean, and as close to the demos as they are noisy
    limits = {"gmr": (6.0, 0.6, 1.0), "baseline": (0.01, 0.01, 0.01), "promp": (1.5, 0.4, 1.0)}[name]
    m = s["rmse_vs_timewise_mean"]
    assert m["pos_mm"] < limits[0] and m["rot_deg"] < limits[1] and m["finger_mm"] < limits[2]
    assert s["rmse_vs_demos"]["pos_mm"] < limits[0] + 5
    assert s["rmse_vs_demos"]["rot_deg"] < 2.0


def test_gmr_uses_its_default_k_and_exports_the_mixture(results):
    res = results["gmr"]
    g = res.gmm
    K = GMRParams().n_components
    assert res.summary["n_components"] == K == 32
    assert g["weights"].shape == (K,) and g["means"].shape == (K, 8) and g["covariances"].shape == (K, 8, 8)
    np.testing.assert_allclose(g["weights"].sum(), 1.0)
    assert list(g["features"]) == ["t", "px", "py", "pz", "rx", "ry", "rz", "d"]
    # the mixture is in xi units: its time means span the demonstration, positions are metres
    assert 0 < g["means"][:, 0].min() and g["means"][:, 0].max() < 25
    assert np.abs(g["means"][:, 1:4]).max() < 0.5
    np.testing.assert_allclose(res.reference.R[0], g["R_ref"] @ so3_exp(res.chart_mean[0, 3:6]))


def test_rotation_covariance_is_at_the_mean_rotation():
    """Monte Carlo: r ~ N(r_hat, S) in the R_ref chart; delta = log(R(t)^T R_ref exp(r)) has
    covariance J_r S J_r^T, which differs from S when r_hat is large."""
    rng = np.random.default_rng(0)
    r_hat = np.array([0.9, -0.6, 1.1])
    A = rng.standard_normal((7, 7)) * 0.02
    cov = (A @ A.T)[None]
    R_ref = R_DOWN
    samples = rng.multivariate_normal(np.r_[0, 0, 0, r_hat, 0], cov[0], 200_000)
    R_mean = R_ref @ so3_exp(r_hat)
    delta = so3_log(R_mean.T @ R_ref @ so3_exp(samples[:, 3:6]))
    emp = np.cov(np.concatenate([samples[:, :3], delta, samples[:, 6:]], 1), rowvar=False)
    got = chart_cov_to_tangent(r_hat[None], cov)[0]
    scale = np.abs(cov[0]).max()
    assert np.abs(got - emp).max() < 0.03 * scale
    assert np.abs(cov[0] - emp).max() > 0.1 * scale  # without the Jacobian it would be wrong
    np.testing.assert_allclose(
        got[3:6, 3:6], so3_right_jacobian(r_hat) @ cov[0, 3:6, 3:6] @ so3_right_jacobian(r_hat).T
    )


def test_constant_finger_distance_does_not_break_the_fit():
    tr = synthetic_trajectories(4, 400, rng=2, constant_finger=0.05)
    res = regress(registry.build("regressor", {"name": "gmr", "n_components": 16}), tr)
    ref = res.reference
    np.testing.assert_allclose(ref.d, 0.05, atol=1e-9)
    assert np.all(np.isfinite(ref.cov))
    assert np.all(ref.cov[:, 6, 6] >= 0) and np.all(ref.cov[:, 6, 6] < 1e-12)
    assert np.abs(ref.cov[:, 6, :6]).max() < 1e-9
    assert res.summary["rmse_vs_demos"]["finger_mm"] < 1e-6
    assert res.summary["rmse_vs_timewise_mean"]["pos_mm"] < 8


def test_wrench_statistics(results, trials):
    ref = results["gmr"].reference
    assert ref.wrench_mean.shape == (2501, 6) and ref.wrench_cov.shape == (2501, 6, 6)
    t = ref.t
    idx = [0, 17, 1234, 2000, 2500]  # each trial's F/T samples within +-5 ms of the query time, averaged
    direct = np.stack([[tr.wrench[np.abs(tr.wrench_t - t[i]) <= 0.005 + 1e-12].mean(0) for i in idx] for tr in trials])
    np.testing.assert_allclose(ref.wrench_mean[idx], direct.mean(0), atol=1e-12)
    np.testing.assert_allclose(ref.wrench_cov[1234], np.cov(direct[:, 2], rowvar=False), atol=1e-12)
    assert ref.wrench_mean[:, 2].min() < -4  # the insertion push on {R}
    assert abs(t[np.argmin(ref.wrench_mean[:, 2])] - 20.0) < 0.5
    no_w = [dataclasses.replace(tr, wrench=None, wrench_t=None) for tr in trials]
    r2 = regress(registry.build("regressor", {"name": "baseline"}), no_w).reference
    assert r2.wrench_mean is None and r2.wrench_cov is None


def test_promp_on_plain_arrays_recovers_spread():
    rng = np.random.default_rng(0)
    offsets = np.array([-0.2, 0.0, 0.1, 0.3])
    ts = [np.linspace(0, 2, 300) for _ in offsets]
    ys = [
        np.stack([np.sin(3 * t) + a, 2 * a + 0 * t], 1) + 1e-3 * rng.standard_normal((300, 2))
        for t, a in zip(ts, offsets)
    ]
    m = ProMP(n_basis=20).fit(ts, ys)
    tq = np.linspace(0.1, 1.9, 50)
    mean, cov = m.predict(tq)
    np.testing.assert_allclose(mean[:, 0], np.sin(3 * tq) + offsets.mean(), atol=0.01)
    v = np.var(offsets, ddof=1)
    np.testing.assert_allclose(cov[:, 0, 0], v, rtol=0.05)
    np.testing.assert_allclose(cov[:, 0, 1], 2 * v, rtol=0.05)  # correlated dimensions
    np.testing.assert_allclose(cov[:, 1, 1], 4 * v, rtol=0.05)


def test_kmeans_init_and_restarts_work(trials):
    res = regress(
        registry.build("regressor", {"name": "gmr", "init": "kmeans", "n_init": 2, "n_components": 8}), trials
    )
    assert res.summary["n_components"] == 8 and res.gmm["weights"].shape == (8,)
    assert res.summary["rmse_vs_timewise_mean"]["pos_mm"] < 30


def test_config_errors_are_one_line():
    from lfd.errors import ConfigError

    with pytest.raises(ConfigError, match="n_components"):
        registry.validate_section("regressor", {"name": "gmr", "n_components": 0})
    with pytest.raises(ConfigError, match="align"):
        registry.validate_section("regressor", {"name": "gmr", "align": "warp"})
    with pytest.raises(ConfigError, match="ncomponents"):
        registry.validate_section("regressor", {"name": "gmr", "ncomponents": 3})


def test_wrench_resampling_is_anti_aliased():
    """A 310 Hz vibration sampled at 960 Hz: interpolation at 100 Hz aliases it, the box mean does not."""
    from lfd.stats.wrench import resample_wrench

    wt = np.arange(0, 5, 1 / 960)
    w = np.zeros((len(wt), 6))
    w[:, 0] = np.sin(2 * np.pi * 310 * wt)
    tq = np.arange(0.1, 4.9, 0.01)
    boxed = resample_wrench([wt], [w], tq, window=0.01)[0, :, 0]
    interp = resample_wrench([wt], [w], tq)[0, :, 0]
    assert np.abs(interp).max() > 0.5 and np.abs(boxed).max() < 0.15


def test_choose_k_by_bic(trials):
    from lfd.stats.reference import choose_k

    res = choose_k(trials, ks=(2, 16))
    assert res["best"] == 16 and res["bic"][1] < res["bic"][0]


def test_too_few_samples_is_an_input_error(trials):
    from lfd.errors import InputError

    short = [dataclasses.replace(tr, valid=np.arange(600) < 10) for tr in trials[:2]]
    with pytest.raises(InputError, match="n_components"):
        regress(registry.build("regressor", {"name": "gmr"}), short)
