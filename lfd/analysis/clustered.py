"""Statistics of trials that come in clusters (robots): rates, means and ratios with cluster-bootstrap
intervals, per-robot Wilson bounds, a paired test of two arms stratified by robot, and Holm's correction.

Trials of one simulated robot are not independent (its link, offset and elasticity errors act on every
one of its trials), so a pooled Wilson interval over robots x trials is too narrow. Every interval here
resamples whole robots with all their trials (the cluster bootstrap; ``scipy.stats.bootstrap`` draws the
robots and does BCa, the statistic aggregates the drawn robots' totals), and the paired test flips the
sign of whole robots. docs/evaluation.md says why each was chosen and what each assumes.

A statistic is a ratio of cluster totals: a rate is sum(successes) / sum(trials), a mean sum(x) / n, the
paired ratio of two arms' means sum(a) / sum(b) over their common trials. The bootstrap resamples the
cluster index and sums the per-cluster totals of the drawn clusters, so one resample costs O(clusters).
"""

from __future__ import annotations

import warnings

import numpy as np
from scipy import stats

__all__ = [
    "LEVEL",
    "N_BOOT",
    "cluster_ratio_ci",
    "cluster_sign_flip_test",
    "clustered_mcnemar",
    "clustered_mean",
    "clustered_rate",
    "holm",
    "paired_rate_difference",
    "paired_ratio_of_means",
    "wilson_bounds",
]

LEVEL = 0.95
N_BOOT = 4000
EXACT_MAX_CLUSTERS = 20  # the sign-flip test enumerates 2**C sign patterns up to here, then draws them


def _clusters(cluster, n: int) -> tuple[np.ndarray, int]:
    """Cluster labels (any hashable values) -> integer codes 0..C-1 and C."""
    c = np.asarray(cluster)
    if c.shape != (n,):
        raise ValueError(f"cluster labels have shape {c.shape}; expected ({n},), one per trial")
    codes, inv = np.unique(c, return_inverse=True)
    return inv.reshape(-1), len(codes)


def wilson_bounds(k, n, level: float = LEVEL) -> tuple[np.ndarray, np.ndarray]:
    """Wilson score interval of k successes in n trials, elementwise over arrays k, n (same shape):
    ``scipy.stats.binomtest(k, n).proportion_ci(level, method="wilson")``; n = 0 gives [0, 1]."""
    k, n = np.broadcast_arrays(np.asarray(k), np.asarray(n))
    lo, hi = np.zeros(k.shape), np.ones(k.shape)
    for i in np.ndindex(k.shape):
        if n[i] > 0:
            ci = stats.binomtest(int(k[i]), int(n[i])).proportion_ci(confidence_level=level, method="wilson")
            lo[i], hi[i] = ci.low, ci.high
    return lo, hi


def cluster_ratio_ci(
    num, den, cluster, *, n_boot: int = N_BOOT, level: float = LEVEL, method: str = "BCa", seed: int = 0
) -> dict:
    """sum(num) / sum(den) over trials and its cluster-bootstrap interval: clusters drawn with replacement,
    each bringing all its trials (BCa by default, ``method="percentile"`` as scipy names it).

    ``num``, ``den``: (n,) per-trial values; ``cluster``: (n,) labels. Returns ``{"estimate", "ci95":
    [lo, hi], "n", "n_clusters", "method"}``; the interval is NaN with fewer than two clusters and
    [estimate, estimate] when every cluster has the same ratio (the bootstrap distribution is one point)."""
    num, den = np.asarray(num, float), np.asarray(den, float)
    if num.shape != den.shape or num.ndim != 1:
        raise ValueError(f"num {num.shape} and den {den.shape}: expected two (n,) arrays")
    inv, C = _clusters(cluster, len(num))
    S_num, S_den = np.bincount(inv, num, C), np.bincount(inv, den, C)
    out = {
        "estimate": float(S_num.sum() / S_den.sum()) if S_den.sum() else float("nan"),
        "ci95": [float("nan"), float("nan")],
        "n": len(num),
        "n_clusters": int(C),
        "method": method,
    }
    if C < 2 or not np.isfinite(out["estimate"]):
        return out
    with np.errstate(invalid="ignore", divide="ignore"):
        per = S_num / S_den
    if np.isfinite(per).all() and np.ptp(per) <= 1e-12:
        out["ci95"] = [out["estimate"], out["estimate"]]
        return out

    def ratio(idx, axis=-1):
        idx = np.asarray(idx, int)
        with np.errstate(invalid="ignore", divide="ignore"):
            return S_num[idx].sum(axis) / S_den[idx].sum(axis)

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", stats.DegenerateDataWarning)
        res = stats.bootstrap(
            (np.arange(C),),
            ratio,
            n_resamples=n_boot,
            vectorized=True,
            confidence_level=level,
            method=method,
            rng=np.random.default_rng(seed),
        )
    out["ci95"] = [float(res.confidence_interval.low), float(res.confidence_interval.high)]
    return out


def clustered_rate(
    success, cluster, *, n_boot: int = N_BOOT, level: float = LEVEL, method: str = "BCa", seed: int = 0
) -> dict:
    """A success rate over clustered trials: ``{"estimate", "ci95", "successes", "n", "n_clusters",
    "wilson_pooled", "per_cluster": {label: {"successes", "n", "wilson"}}, "min_cluster_wilson_lo"}``.

    ``ci95`` is the cluster bootstrap's interval widened, where narrower, to the pooled Wilson interval
    of all trials: clustering can only add variance (a negative within-robot correlation is not
    credible here), and at 0 % or 100 % the bootstrap distribution is a single point."""
    s = np.asarray(success, bool)
    labels = np.asarray(cluster)
    out = cluster_ratio_ci(
        s.astype(float), np.ones(len(s)), labels, n_boot=n_boot, level=level, method=method, seed=seed
    )
    k, n = int(s.sum()), len(s)
    w_lo, w_hi = wilson_bounds(k, n, level)
    lo, hi = out["ci95"]
    if np.isfinite(lo):
        out["ci95"] = [float(min(lo, w_lo)), float(max(hi, w_hi))]
    codes, inv = np.unique(labels, return_inverse=True)
    kc, nc = np.bincount(inv, s, len(codes)).astype(int), np.bincount(inv, minlength=len(codes))
    c_lo, c_hi = wilson_bounds(kc, nc, level)
    out.update(
        successes=k,
        wilson_pooled=[float(w_lo), float(w_hi)],
        per_cluster={
            _key(c): {"successes": int(a), "n": int(b), "wilson": [float(x), float(y)]}
            for c, a, b, x, y in zip(codes, kc, nc, c_lo, c_hi)
        },
        min_cluster_wilson_lo=float(c_lo.min()) if len(codes) else float("nan"),
    )
    return out


def _key(label):
    return label.item() if isinstance(label, np.generic) else label


def clustered_mean(
    x, cluster, *, n_boot: int = N_BOOT, level: float = LEVEL, method: str = "BCa", seed: int = 0
) -> dict:
    """The mean of x over its finite trials with a cluster-bootstrap interval (``cluster_ratio_ci``)."""
    x = np.asarray(x, float)
    ok = np.isfinite(x)
    return cluster_ratio_ci(
        x[ok], np.ones(int(ok.sum())), np.asarray(cluster)[ok], n_boot=n_boot, level=level, method=method, seed=seed
    )


def paired_ratio_of_means(
    a, b, cluster, *, n_boot: int = N_BOOT, level: float = LEVEL, method: str = "BCa", seed: int = 0
) -> dict:
    """mean(a) / mean(b) over the paired trials where both are finite (a[i], b[i]: the same trial under
    two arms), with a cluster-bootstrap interval that draws robots with all their pairs."""
    a, b = np.asarray(a, float), np.asarray(b, float)
    if a.shape != b.shape:
        raise ValueError(f"paired_ratio_of_means: a {a.shape} and b {b.shape}: expected the same trials")
    ok = np.isfinite(a) & np.isfinite(b)
    return cluster_ratio_ci(a[ok], b[ok], np.asarray(cluster)[ok], n_boot=n_boot, level=level, method=method, seed=seed)


def paired_rate_difference(
    a, b, cluster, *, n_boot: int = N_BOOT, level: float = LEVEL, method: str = "BCa", seed: int = 0
) -> dict:
    """rate(a) - rate(b) over paired binary outcomes, with a cluster-bootstrap interval."""
    d = np.asarray(a, float) - np.asarray(b, float)
    return cluster_ratio_ci(d, np.ones(len(d)), cluster, n_boot=n_boot, level=level, method=method, seed=seed)


def cluster_sign_flip_test(a, b, cluster, *, n_draws: int = 200_000, seed: int = 0) -> dict:
    """Two-sided paired test of two arms' binary outcomes (a[i], b[i]: the same trial), stratified by
    cluster: d_r = (A-only) - (B-only) trials of robot r, T = sum_r d_r. Under "no difference" the arms'
    labels are exchangeable within each robot, so every robot's d_r is as likely with either sign; p is
    the share of the 2^C sign patterns with |T*| >= |T| (exact, enumerated up to 20 robots with d_r != 0,
    else ``n_draws`` seeded random patterns, p = (1 + hits) / (1 + n_draws)).

    Conditional on |d_r|, it holds for any correlation of the trials within a robot (the pooled exact
    McNemar does not). Returns ``{"p", "a_only", "b_only", "d_per_cluster", "n_clusters", "exact"}``."""
    a, b = np.asarray(a, bool), np.asarray(b, bool)
    if a.shape != b.shape or a.ndim != 1:
        raise ValueError(f"cluster_sign_flip_test: a {a.shape} and b {b.shape}: expected two equal (n,) arrays")
    inv, C = _clusters(cluster, len(a))
    d = np.bincount(inv, (a & ~b).astype(float) - (~a & b), C)
    out = {
        "a_only": int((a & ~b).sum()),
        "b_only": int((~a & b).sum()),
        "d_per_cluster": d.astype(int).tolist(),
        "n_clusters": int(C),
    }
    dn = d[d != 0]
    T = abs(dn.sum())
    if T == 0:
        return {**out, "p": 1.0, "exact": True}
    m = len(dn)
    if m <= EXACT_MAX_CLUSTERS:
        bits = (np.arange(2**m)[:, None] >> np.arange(m)) & 1
        Tstar = np.abs((1 - 2 * bits) @ dn)
        return {**out, "p": float(np.mean(Tstar >= T - 1e-9)), "exact": True}
    signs = np.random.default_rng(seed).choice([-1.0, 1.0], size=(n_draws, m))
    hits = int(np.sum(np.abs(signs @ dn) >= T - 1e-9))
    return {**out, "p": (1 + hits) / (1 + n_draws), "exact": False}


def clustered_mcnemar(a, b, cluster) -> dict:
    """Durkalski et al. (2003)'s McNemar test for clustered pairs: X = (sum_r d_r)^2 / sum_r d_r^2 with
    d_r = (A-only) - (B-only) of cluster r, chi-square with 1 df (asymptotic: a reference beside the
    exact sign-flip test). ``{"statistic", "p"}``; p = 1 when every d_r is 0."""
    a, b = np.asarray(a, bool), np.asarray(b, bool)
    inv, C = _clusters(cluster, len(a))
    d = np.bincount(inv, (a & ~b).astype(float) - (~a & b), C)
    den = float(np.sum(d**2))
    if den == 0:
        return {"statistic": 0.0, "p": 1.0}
    x = float(d.sum() ** 2 / den)
    return {"statistic": x, "p": float(stats.chi2.sf(x, 1))}


def holm(p) -> np.ndarray:
    """Holm's step-down adjusted p-values of one family (NaN entries are left out of the family and stay
    NaN): the i-th smallest of m is multiplied by m - i + 1, then made monotone and capped at 1."""
    p = np.asarray(p, float)
    out = np.full(p.shape, np.nan)
    ok = np.isfinite(p)
    q = p[ok]
    m = len(q)
    if m == 0:
        return out
    order = np.argsort(q, kind="stable")
    adj = np.minimum(1.0, np.maximum.accumulate(q[order] * (m - np.arange(m))))
    res = np.empty(m)
    res[order] = adj
    out[ok] = res
    return out
