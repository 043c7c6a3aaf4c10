"""Vectorised GMR against the independent `gmr` package (>= 2.0.3) on the same mixture."""

import gmr
import numpy as np
import pytest

from lfd.stats.gmr import GaussianMixtureRegression, Standardiser
from lfd.stats.gmr_selection import bic_scan
from lfd.stats.mixture import Conditioner, Mixture, condition


def _peer(mix: Mixture) -> gmr.GMM:
    return gmr.GMM(mix.n_components, priors=mix.weights, means=mix.means, covariances=mix.covariances)


def test_gmr_package_version():
    from importlib.metadata import version

    assert tuple(int(x) for x in version("gmr").split(".")[:3]) >= (2, 0, 3)  # 2.0.2 broke condition()


@pytest.mark.parametrize("in_idx", [[0], [0, 2]])
def test_condition_matches_gmr_package(random_mixture, in_idx):
    rng = np.random.default_rng(0)
    x = rng.standard_normal((40, len(in_idx))) * 2
    mean, cov = condition(random_mixture, x, in_idx)
    peer = _peer(random_mixture)
    for i in range(len(x)):
        mvn = peer.condition(in_idx, x[i]).to_mvn()
        np.testing.assert_allclose(mean[i], mvn.mean, rtol=1e-9, atol=1e-10)
        np.testing.assert_allclose(cov[i], mvn.covariance, rtol=1e-8, atol=1e-10)
    np.testing.assert_allclose(mean, peer.predict(in_idx, x), rtol=1e-9, atol=1e-10)


def test_fitted_time_mixture_matches_gmr_package(trials):
    """The regressor's own fitted mixture (xi units, 16 components) conditioned on time."""
    from lfd.stats.dataset import build_demos

    demos = build_demos(trials)
    xi = demos.xi
    g = GaussianMixtureRegression(16, init="time", coarse=1, tol=1e-4).fit(xi[:, 0], xi[:, 1:])
    tq = np.linspace(0, 25, 37)
    mean, cov = g.predict(tq)
    peer = _peer(g.mixture)
    for i, t in enumerate(tq):
        mvn = peer.condition([0], [t]).to_mvn()
        np.testing.assert_allclose(mean[i], mvn.mean, rtol=1e-7, atol=1e-9)
        np.testing.assert_allclose(cov[i], mvn.covariance, rtol=1e-6, atol=1e-12)
    # the covariance is the total one: at least the responsibility-weighted within-component part
    assert np.all(np.linalg.eigvalsh(cov) > 0)


def test_total_covariance_includes_between_component_spread():
    """Two equally weighted components at the same t, means +-1 apart: variance = within + 1."""
    mix = Mixture([0.5, 0.5], [[0.0, -1.0], [0.0, 1.0]], [np.diag([1.0, 0.01]), np.diag([1.0, 0.01])])
    mean, cov = condition(mix, np.array([0.0, 0.7]), [0])
    np.testing.assert_allclose(mean[:, 0], 0.0, atol=1e-12)
    np.testing.assert_allclose(cov[:, 0, 0], 1.01, rtol=1e-12)


def test_far_queries_stay_finite_log_space(random_mixture):
    """Far from every component the densities underflow to 0 in linear space; in log space the
    responsibilities still go to the most likely component, and nothing is NaN."""
    mix = random_mixture
    x = np.array([[1e3], [-1e4], [5e2]])
    mean, cov, h = Conditioner(mix, [0])(x, return_h=True)
    assert np.all(np.isfinite(mean)) and np.all(np.isfinite(cov))
    var = mix.covariances[:, 0, 0]
    logp = np.log(mix.weights) - 0.5 * np.log(var) - 0.5 * (x - mix.means[:, 0]) ** 2 / var
    np.testing.assert_array_equal(np.argmax(h, 1), np.argmax(logp, 1))
    np.testing.assert_allclose(h.max(1), 1.0)


def test_conditioner_rejects_bad_indices(random_mixture):
    with pytest.raises(ValueError):
        Conditioner(random_mixture, [0], [0, 1])
    with pytest.raises(ValueError):
        Conditioner(random_mixture, [0])(np.zeros((3, 2)))


def test_regression_on_plain_arrays_two_inputs():
    """Core GMR on non-pose data: y = [sin(a) + b, cos(a)] on a 2-D input."""
    rng = np.random.default_rng(0)
    X = rng.uniform(-3, 3, (4000, 2))
    Y = np.stack([np.sin(X[:, 0]) + 0.3 * X[:, 1], np.cos(X[:, 0])], 1) + 0.01 * rng.standard_normal((4000, 2))
    g = GaussianMixtureRegression(12, n_init=2, init="kmeans", coarse=1, tol=1e-4).fit(X, Y)
    Xq = rng.uniform(-2.5, 2.5, (200, 2))
    m, c = g.predict(Xq)
    truth = np.stack([np.sin(Xq[:, 0]) + 0.3 * Xq[:, 1], np.cos(Xq[:, 0])], 1)
    assert np.sqrt(np.mean((m - truth) ** 2)) < 0.08
    assert c.shape == (200, 2, 2) and np.all(np.linalg.eigvalsh(c) > 0)
    np.testing.assert_allclose(g.predict(Xq, return_cov=False), m)


def test_standardised_prediction_equals_conditioning_in_data_units():
    """Predicting in z units and mapping back == conditioning the un-standardised mixture."""
    rng = np.random.default_rng(1)
    t = np.tile(np.linspace(0, 10, 500), 3)
    Y = np.stack([1e-3 * np.sin(t), 50 + 20 * np.cos(t)], 1) + rng.standard_normal((1500, 2)) * [1e-5, 0.1]
    g = GaussianMixtureRegression(8, init="time", coarse=1, tol=1e-4).fit(t, Y)
    tq = np.linspace(0, 10, 50)
    m, c = g.predict(tq)
    m2, c2 = condition(g.mixture, tq, [0])
    np.testing.assert_allclose(m, m2, rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(c, c2, rtol=1e-7, atol=1e-16)
    assert np.sqrt(np.mean((m[:, 0] - 1e-3 * np.sin(tq)) ** 2)) < 1e-4  # 1e-3-scale signal still fitted


def test_constant_output_does_not_break_fit():
    """A constant dimension (finger closed): zero spread, standardised with a floor, finite fit."""
    t = np.tile(np.linspace(0, 5, 400), 4)
    Y = np.stack([np.sin(t), np.full_like(t, 0.05)], 1)
    g = GaussianMixtureRegression(10, init="kmeans", coarse=1, tol=1e-4).fit(t, Y)
    m, c = g.predict(np.linspace(0, 5, 30))
    np.testing.assert_allclose(m[:, 1], 0.05, atol=1e-9)
    assert np.all(np.isfinite(c)) and np.all(c[:, 1, 1] >= 0) and np.all(c[:, 1, 1] < 1e-12)
    assert Standardiser.fit(Y).scale[1] == pytest.approx(1e-6)


def test_bic_scan_prefers_enough_components():
    rng = np.random.default_rng(2)
    t = np.tile(np.linspace(0, 1, 300), 3)
    y = np.where(t < 0.5, 0.0, 1.0) + np.sin(8 * t) * 0.3 + 0.01 * rng.standard_normal(len(t))
    res = bic_scan(t, y, ks=(1, 2, 8), init="kmeans")
    assert res["k"] == [1, 2, 8] and len(res["bic"]) == 3
    assert res["best"] == 8 and res["bic"][2] < res["bic"][0]


def test_time_init_is_deterministic(trials):
    from lfd.stats.dataset import build_demos

    xi = build_demos(trials).xi
    a = GaussianMixtureRegression(6, init="time", random_state=1, coarse=1, tol=1e-4).fit(xi[:, 0], xi[:, 1:]).mixture
    b = GaussianMixtureRegression(6, init="time", random_state=2, coarse=1, tol=1e-4).fit(xi[:, 0], xi[:, 1:]).mixture
    np.testing.assert_allclose(a.means, b.means)


def test_covariance_accurate_with_large_offsets():
    """Outputs ~1e6 with ~1e-2 spread: the 1-input fast path works in centred coordinates, so it
    matches the exact (mean-centred) formula; E[m m^T] - mean mean^T in raw units would not."""
    rng = np.random.default_rng(0)
    t = np.tile(np.linspace(1000, 1010, 500), 3)
    Y = np.stack([1e6 + np.sin(t) * 1e-2, 5 + t * 1e-3], 1) + rng.standard_normal((1500, 2)) * 1e-4
    mix = GaussianMixtureRegression(8, init="time", coarse=1, tol=1e-4).fit(t, Y).mixture
    tq = np.linspace(1000, 1010, 20)
    cond = Conditioner(mix, [0])
    _, cov, h = cond(tq, return_h=True)
    mk = cond.mu_O[None] + (tq[:, None, None] - cond.mu_I[None]) * cond.A[None, :, :, 0]
    mean = np.einsum("tk,tko->to", h, mk)
    dm = mk - mean[:, None]
    exact = np.einsum("tk,kij->tij", h, cond.C) + np.einsum("tk,tki,tkj->tij", h, dm, dm)
    assert np.abs(cov - exact).max() < 1e-6 * np.abs(exact).max()


def test_the_library_the_api_and_the_pipeline_share_one_set_of_fit_defaults():
    """fit_mixture, GaussianMixtureRegression, lfd.fit_gmr and regressor=gmr default to MixtureFit's values, so the
    same call fits the same model (a default written twice would drift: K = 16 against 32 did)."""
    import inspect

    import lfd
    from lfd.stats.gmr import MixtureFit, fit_mixture
    from lfd.stats.regressors import GMRParams
    from lfd.stats.tpgmm import TPGMMParams

    fit = MixtureFit()
    for fn in (fit_mixture, GaussianMixtureRegression):
        params = inspect.signature(fn).parameters
        assert {k: params[k].default for k in MixtureFit.model_fields} == fit.model_dump(), fn
    assert inspect.signature(lfd.fit_gmr).parameters["n_components"].default == fit.n_components
    assert {k: getattr(GMRParams(), k) for k in MixtureFit.model_fields} == fit.model_dump()
    shared = set(TPGMMParams.model_fields) & set(MixtureFit.model_fields)
    assert shared and {k: getattr(TPGMMParams(), k) for k in shared} == {k: getattr(fit, k) for k in shared}
    t = np.linspace(0.0, 1.0, 300)
    y = np.c_[np.sin(3 * t), np.cos(2 * t)]
    a, b = lfd.fit_gmr(t, y).mixture, GaussianMixtureRegression(**fit.model_dump()).fit(t, y).mixture
    assert a.weights.shape == (32,) and np.array_equal(a.means, b.means)
