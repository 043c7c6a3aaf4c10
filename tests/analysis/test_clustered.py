"""Robot-clustered statistics (lfd.analysis.clustered) against known results and a coverage simulation."""

import math

import numpy as np
import pytest
from scipy import stats

from lfd.analysis import clustered as cl
from lfd.analysis.haptics import wilson_interval
from lfd.analysis.proportions import mcnemar_exact


def _wilson_closed_form(k, n, z=1.959963984540054):
    """The hand-written Wilson interval lfd used before scipy's (kept here as the reference)."""
    p = k / n
    den = 1 + z * z / n
    centre = (p + z * z / (2 * n)) / den
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / den
    return (0.0 if k == 0 else max(0.0, centre - half), 1.0 if k == n else min(1.0, centre + half))


def test_scipy_wilson_and_mcnemar_give_the_numbers_of_the_hand_written_ones():
    for n in (1, 2, 3, 7, 8, 30, 90, 300):
        for k in range(n + 1):
            np.testing.assert_allclose(wilson_interval(k, n), _wilson_closed_form(k, n), rtol=0, atol=1e-14)
    k, n = np.array([0, 3, 29, 30]), np.array([30, 8, 30, 30])
    lo, hi = cl.wilson_bounds(k, n)
    np.testing.assert_allclose(np.c_[lo, hi], [_wilson_closed_form(a, b) for a, b in zip(k, n)], atol=1e-14)
    assert cl.wilson_bounds(0, 0) == (0.0, 1.0)
    for b in range(25):
        for c in range(25):
            old = 1.0 if b + c == 0 else min(1.0, 2.0 * stats.binom.cdf(min(b, c), b + c, 0.5))
            assert mcnemar_exact(b, c) == pytest.approx(old, abs=2e-15)


def test_one_trial_per_cluster_is_scipys_ordinary_bootstrap():
    x = np.random.default_rng(3).normal(2.0, 1.0, 25)
    for method in ("BCa", "percentile"):
        ours = cl.cluster_ratio_ci(x, np.ones(25), np.arange(25), n_boot=999, method=method, seed=5)
        ref = stats.bootstrap((x,), np.mean, n_resamples=999, method=method, rng=np.random.default_rng(5))
        assert ours["estimate"] == pytest.approx(x.mean(), abs=1e-14)
        ci = ref.confidence_interval
        np.testing.assert_allclose(ours["ci95"], [ci.low, ci.high], atol=1e-12)


def test_a_cluster_counts_once_however_many_trials_it_has():
    """Robots whose trials all agree: the rate's interval is the bootstrap of the 12 robot outcomes,
    not of 12 x 30 independent trials (and never narrower than the pooled Wilson)."""
    robot_ok = np.array([1, 1, 1, 0, 1, 1, 0, 1, 1, 1, 0, 1], bool)
    m = 30
    out = cl.clustered_rate(np.repeat(robot_ok, m), np.repeat(np.arange(12), m), n_boot=2000, seed=1)
    ref = stats.bootstrap((robot_ok.astype(float),), np.mean, n_resamples=2000, rng=np.random.default_rng(1))
    lo, hi = out["ci95"]
    np.testing.assert_allclose(
        [lo, hi],
        [
            min(ref.confidence_interval.low, out["wilson_pooled"][0]),
            max(ref.confidence_interval.high, out["wilson_pooled"][1]),
        ],
        atol=1e-12,
    )
    assert hi - lo > 2.5 * (out["wilson_pooled"][1] - out["wilson_pooled"][0])
    assert out["successes"] == 9 * m and out["estimate"] == pytest.approx(0.75)
    assert out["min_cluster_wilson_lo"] == 0.0 and out["per_cluster"][0] == {
        "successes": m,
        "n": m,
        "wilson": list(wilson_interval(m, m)),
    }


def test_degenerate_and_single_cluster_intervals():
    ok = np.ones(60, bool)
    out = cl.clustered_rate(ok, np.repeat([1000, 1001], 30))
    assert out["estimate"] == 1.0 and out["ci95"] == out["wilson_pooled"] == list(wilson_interval(60, 60))
    assert out["min_cluster_wilson_lo"] == pytest.approx(wilson_interval(30, 30)[0])
    one = cl.cluster_ratio_ci(np.ones(5), np.ones(5), np.zeros(5))
    assert one["n_clusters"] == 1 and all(math.isnan(v) for v in one["ci95"])


def test_paired_ratio_of_means_drops_unpaired_trials():
    a = np.array([1.0, 2.0, np.nan, 4.0, 1.0, 1.0])
    b = np.array([2.0, 2.0, 3.0, np.nan, 2.0, 4.0])
    r = cl.paired_ratio_of_means(a, b, [0, 0, 1, 1, 2, 2], n_boot=500)
    assert r["n"] == 4 and r["n_clusters"] == 2 and r["estimate"] == pytest.approx(5.0 / 10.0)


def _pairs(d_per_robot, extra_concordant=3):
    """Paired outcomes whose robot r has d_r more A-only than B-only trials (plus concordant ones)."""
    a, b, g = [], [], []
    for r, d in enumerate(d_per_robot):
        n = abs(d)
        a += [d > 0] * n + [True] * extra_concordant
        b += [d < 0] * n + [True] * extra_concordant
        g += [r] * (n + extra_concordant)
    return np.array(a), np.array(b), np.array(g)


def test_sign_flip_test_against_hand_enumeration():
    a, b, g = _pairs([3, 1])  # T = 4 of {4, 2, -2, -4}: 2 of 4 patterns reach |T| >= 4
    assert cl.cluster_sign_flip_test(a, b, g)["p"] == 0.5
    a, b, g = _pairs([2, 2, 2, 0])  # the zero robot does not count: 2 of 8
    out = cl.cluster_sign_flip_test(a, b, g)
    assert out["p"] == 0.25 and out["exact"] and out["d_per_cluster"] == [2, 2, 2, 0]
    a, b, g = _pairs([1] * 10)  # every robot favours A: 2 / 2^10
    assert cl.cluster_sign_flip_test(a, b, g)["p"] == pytest.approx(2 / 1024)
    a, b, g = _pairs([0, 0])
    assert cl.cluster_sign_flip_test(a, b, g)["p"] == 1.0


def test_sign_flip_does_not_gain_from_repeating_a_robots_trials_where_mcnemar_does():
    a, b, g = _pairs([3, 2, -1, 2, 1])
    p1 = cl.cluster_sign_flip_test(a, b, g)["p"]
    a5, b5, g5 = np.repeat(a, 5), np.repeat(b, 5), np.repeat(g, 5)
    assert cl.cluster_sign_flip_test(a5, b5, g5)["p"] == p1
    m1 = mcnemar_exact(int((a & ~b).sum()), int((~a & b).sum()))
    m5 = mcnemar_exact(int((a5 & ~b5).sum()), int((~a5 & b5).sum()))
    assert m5 < m1 / 10


def test_sign_flip_draws_agree_with_the_enumeration(monkeypatch):
    a, b, g = _pairs([3, 2, -1, 2, 1, -2, 4, 1, 1, -1])
    exact = cl.cluster_sign_flip_test(a, b, g)["p"]
    monkeypatch.setattr(cl, "EXACT_MAX_CLUSTERS", 0)
    drawn = cl.cluster_sign_flip_test(a, b, g, n_draws=100_000, seed=2)
    assert not drawn["exact"] and drawn["p"] == pytest.approx(exact, abs=0.005)


def test_clustered_mcnemar_is_durkalskis_statistic():
    a, b, g = _pairs([2, -1, 3])
    out = cl.clustered_mcnemar(a, b, g)
    assert out["statistic"] == pytest.approx(16 / 14) and out["p"] == pytest.approx(stats.chi2.sf(16 / 14, 1))


def test_holm_step_down():
    np.testing.assert_allclose(cl.holm([0.01, 0.04, 0.03, 0.005]), [0.03, 0.06, 0.06, 0.02])
    out = cl.holm([0.2, np.nan, 0.9, 0.01])
    np.testing.assert_allclose(out[[0, 2, 3]], [0.4, 0.9, 0.03])
    assert np.isnan(out[1]) and cl.holm([]).shape == (0,)


def test_clustered_interval_covers_where_the_pooled_wilson_does_not():
    """Synthetic robots: rate 0.8 on average, each robot's own rate drawn from Beta(1.87, 0.47) (within-
    robot correlation 0.3), 20 robots x 30 trials. The robot-clustered interval covers the true rate about
    95 % of the time; the pooled Wilson interval, which counts 600 independent trials, about half."""
    rng = np.random.default_rng(11)
    R, C, m, true = 200, 20, 30, 0.8
    robots = np.repeat(np.arange(C), m)
    hits_c = hits_w = 0
    for r in range(R):
        s = (rng.random((C, m)) < rng.beta(1.87, 0.47, C)[:, None]).ravel()
        lo, hi = cl.cluster_ratio_ci(s.astype(float), np.ones(C * m), robots, n_boot=1000, seed=r)["ci95"]
        w_lo, w_hi = cl.wilson_bounds(int(s.sum()), C * m)
        hits_c += min(lo, w_lo) <= true <= max(hi, w_hi)
        hits_w += w_lo <= true <= w_hi
    assert 0.90 <= hits_c / R <= 0.99
    assert hits_w / R < 0.7
