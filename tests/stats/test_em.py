"""The vectorised NumPy EM against scikit-learn, and the choice of the EM start by held-out likelihood."""

import subprocess
import warnings

import numpy as np
import pytest
from sklearn.mixture import GaussianMixture

from lfd.stats import em
from lfd.stats.gmr import GaussianMixtureRegression, Standardiser, fit_mixture, time_binned_init
from lfd.stats.gmr_selection import Candidate, candidates, leave_one_out


@pytest.fixture(scope="module")
def Z(trials):
    from lfd.stats.dataset import build_demos

    xi = build_demos(trials).xi
    return Standardiser.fit(xi)(xi)


def _sklearn_from(Z, start, reg, tol, max_iter=200):
    w, m, C = start
    g = GaussianMixture(
        len(w),
        covariance_type="full",
        reg_covar=reg,
        tol=tol,
        max_iter=max_iter,
        weights_init=w,
        means_init=m,
        precisions_init=np.linalg.inv(C),
    )
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return g.fit(Z)


@pytest.mark.parametrize("K", [4, 12])
def test_em_matches_sklearn_from_the_same_start(Z, K):
    reg, tol = 1e-5, 1e-4
    start = time_binned_init(Z, K, reg)
    ours = em.run_em(Z, *start, reg_covar=reg, max_iter=200, tol=tol)
    sk = _sklearn_from(Z, start, reg, tol)
    assert ours.n_iter == sk.n_iter_ and ours.converged == sk.converged_
    ll = em.score_samples(Z, ours.weights, ours.means, ours.covariances).mean()
    assert abs(ll - sk.score(Z)) < 1e-6
    assert abs(ours.lower_bound - sk.lower_bound_) < 1e-6
    np.testing.assert_allclose(ours.weights, sk.weights_, atol=1e-7)
    np.testing.assert_allclose(ours.means, sk.means_, atol=1e-6)
    np.testing.assert_allclose(ours.covariances, sk.covariances_, atol=1e-6)


@pytest.mark.parametrize("init", ["kmeans", "k-means++", "random_from_data"])
def test_fit_mixture_numpy_equals_sklearn_for_random_inits(Z, init):
    """The same seed gives the same initialisation in both, so the same mixture."""
    a, ia = fit_mixture(Z, 6, init=init, n_init=2, random_state=3, tol=1e-4, em="numpy", coarse=1)
    b, ib = fit_mixture(Z, 6, init=init, n_init=2, random_state=3, tol=1e-4, em="sklearn", coarse=1)
    assert ia.n_iter == ib.n_iter
    assert abs(ia.lower_bound - ib.lower_bound) < 1e-6
    np.testing.assert_allclose(a.means, b.means, atol=1e-6)
    np.testing.assert_allclose(a.covariances, b.covariances, atol=1e-6)


def test_log_likelihood_never_decreases(Z):
    """EM's ascent property (exact for reg_covar -> 0; a larger reg_covar is a fixed bias of the M-step)."""
    reg = 1e-10
    resp = em.initial_resp(Z, 8, "kmeans", np.random.RandomState(0))
    nk, m, C = em.m_step(Z, em._moments(Z), resp.T, reg)
    res = em.run_em(Z, nk / len(Z), m, C, reg_covar=reg, max_iter=60, tol=0.0)
    assert res.n_iter == 60 and not res.converged
    assert np.all(np.diff(res.history) > -1e-10)
    assert res.history[-1] - res.history[0] > 0.5  # it did climb


def test_log_density_matches_direct_formula(random_mixture):
    from scipy.stats import multivariate_normal

    mix = random_mixture
    X = np.random.default_rng(1).standard_normal((50, mix.n_features)) * 2
    direct = np.log(
        sum(w * multivariate_normal(m, c).pdf(X) for w, m, c in zip(mix.weights, mix.means, mix.covariances))
    )
    np.testing.assert_allclose(em.score_samples(X, mix.weights, mix.means, mix.covariances), direct, rtol=1e-10)
    np.testing.assert_allclose(mix.log_pdf(X), direct, rtol=1e-10)


def test_singular_covariance_is_a_clear_error():
    with pytest.raises(em.EMError, match="reg_covar"):
        em.precision_cholesky(np.zeros((2, 3, 3)))


def test_coarse_start_needs_fewer_full_iterations(trials):
    from lfd.stats.dataset import build_demos

    xi = build_demos(trials).xi
    direct = GaussianMixtureRegression(16, init="time", tol=1e-3, coarse=1).fit(xi[:, 0], xi[:, 1:])
    coarse = GaussianMixtureRegression(16, init="time", tol=1e-3, coarse=4).fit(xi[:, 0], xi[:, 1:])
    assert coarse.info_.coarse_iter > 0 and direct.info_.coarse_iter == 0
    assert coarse.info_.n_iter < direct.info_.n_iter
    assert coarse.score() > direct.score() - 0.05  # a start as good, in mean log-likelihood per sample


# ------------------------------------------------------------------------------------------------
def _bimodal_groups(n_groups=3, n=400, seed=0):
    """y is -3 or +3 at random whatever t is: K = 2 equal-count time bins start both components over
    both modes, a fixed point EM does not leave; k-means separates the modes."""
    rng = np.random.default_rng(seed)
    xs = [np.linspace(0, 1, n) for _ in range(n_groups)]
    ys = [rng.choice([-3.0, 3.0], n) + 0.05 * rng.standard_normal(n) for _ in range(n_groups)]
    return xs, ys


def test_held_out_selection_picks_the_better_start():
    xs, ys = _bimodal_groups()
    cands = [Candidate("time"), Candidate("kmeans", 0)]
    res = leave_one_out(xs, ys, cands, n_components=2, tol=1e-6, coarse=1)
    by = {h.candidate.label: h for h in res}
    assert len(by["time"].loglik) == 3 and by["time"].failed is None
    # the separated modes: each component's y spread is the noise (0.05), not the modes' (3)
    assert by["kmeans/0"].mean_loglik > by["time"].mean_loglik + 2.0
    assert max(res, key=lambda h: h.mean_loglik).candidate == Candidate("kmeans", 0)


def test_candidates_time_once_and_seeds_per_random_init():
    c = candidates(["time", "kmeans", "time", "k-means++"], restarts=2, seed=10)
    assert [x.label for x in c] == ["time", "kmeans/10", "kmeans/11", "k-means++/10", "k-means++/11"]
    with pytest.raises(ValueError, match="init='nope'"):
        candidates(["nope"], 1)


def test_regressor_summary_has_held_out_scores(trials):
    from lfd import registry
    from lfd.stats.reference import regress

    res = regress(
        registry.build(
            "regressor", {"name": "gmr", "n_components": 8, "select_inits": ["time", "k-means++"], "select_restarts": 1}
        ),
        trials,
    )
    s = res.summary
    assert set(s["selection"]["candidates"]) == {"time", f"k-means++/{0}"}
    assert s["selection"]["chosen"] in s["selection"]["candidates"]
    best = max(s["selection"]["candidates"].values())
    assert s["held_out"]["loglik_per_sample"] == pytest.approx(best)
    assert s["held_out"]["n_folds"] == len(trials)
    # held out, the error is larger than the in-sample error against the same demonstrations
    assert s["held_out"]["pos_mm"] > s["rmse_vs_demos"]["pos_mm"] * 0.9 > 0
    assert 0 < s["held_out"]["rot_deg"] < 90 and s["held_out"]["finger_mm"] > 0
    off = regress(registry.build("regressor", {"name": "gmr", "n_components": 8, "select": False}), trials).summary
    assert "held_out" not in off and off["init"] == "time"


def test_too_many_candidates_refused_in_one_line(lfd_cli, tmp_path):
    p = subprocess.run(
        [lfd_cli, "regressor.select_restarts=9", "stages=[regressor]", f"run_dir={tmp_path / 'run'}"],
        cwd=tmp_path,
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert p.returncode == 2
    err = [ln for ln in p.stderr.strip().splitlines() if ln]
    assert len(err) == 1 and "regressor.select_restarts" in err[0] and "at most 8" in err[0], p.stderr


def test_kmeans_plusplus_seeds_equal_sklearns(Z):
    from sklearn.cluster import kmeans_plusplus

    for seed in range(3):
        _, ref = kmeans_plusplus(Z, 16, random_state=np.random.RandomState(seed))
        np.testing.assert_array_equal(em.kmeans_plusplus(Z, 16, np.random.RandomState(seed)), ref)


def test_one_demonstration_skips_selection_and_says_so(trials):
    from lfd import registry
    from lfd.stats.reference import regress

    s = regress(registry.build("regressor", {"name": "gmr", "n_components": 8}), trials[:1]).summary
    assert (
        "held_out" not in s and s["selection"]["chosen"] == "time" and "one demonstration" in s["selection"]["skipped"]
    )
