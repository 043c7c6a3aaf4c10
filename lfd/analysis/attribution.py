"""What decides a replay's success: per-trial attribution to each displacement component.

For each component c (dx, dy in mm, dyaw in deg, and the in-hand offset when it is known):

* ``auc_abs``: AUC of |c| for telling failures from successes (1 = every failure has a larger
  |c| than every success, 0.5 = |c| does not matter), with a stratified bootstrap 95% CI;
* ``auc_signed``: the same for c itself (far from 0.5: failures lie on one side, a bias);
* ``logistic``: the fit P(success) = 1 / (1 + exp(-(b0 + b1 |c|))) by Newton's method with a
  small ridge on b1 (a perfectly separated sample would send it to infinity; ``separated`` says
  so), and ``c50`` = -b0 / b1, the |c| at which success falls to one half.

``joint_logistic`` fits all components at once on standardised |c| (b per standard deviation), so
the components' weights can be compared. ``success_by_level`` tabulates the success rate with a
Wilson interval per value (a deterministic sweep) or per quantile bin (random displacements).
"""

from __future__ import annotations

import numpy as np

from lfd.analysis.bootstrap import bootstrap_auc
from lfd.analysis.haptics import wilson_interval

RIDGE = 1e-2  # on the standardised slope: bounds it when the classes separate


def logistic_fit(X: np.ndarray, y: np.ndarray, ridge: float = RIDGE, iters: int = 100) -> dict:
    """Logistic regression of y (n,) in {0, 1} on X (n, p) (an intercept is added), by Newton's
    method on the penalised log-likelihood (ridge on the slopes, in units of standardised X).

    Returns ``{"intercept", "coef": [p], "log_lik", "n", "separated"}`` in the units of X.
    """
    X = np.asarray(X, float).reshape(len(y), -1)
    y = np.asarray(y, float)
    n, p = X.shape
    mu, sd = X.mean(0), X.std(0)
    sd = np.where(sd > 0, sd, 1.0)
    Z = np.column_stack([np.ones(n), (X - mu) / sd])
    w = np.zeros(p + 1)
    pen = np.r_[0.0, np.full(p, ridge)]
    for _ in range(iters):
        eta = np.clip(Z @ w, -30, 30)
        pr = 1 / (1 + np.exp(-eta))
        g = Z.T @ (y - pr) - pen * w
        H = (Z * (pr * (1 - pr))[:, None]).T @ Z + np.diag(pen) + 1e-12 * np.eye(p + 1)
        step = np.linalg.solve(H, g)
        w = w + step
        if np.max(np.abs(step)) < 1e-10:
            break
    eta = np.clip(Z @ w, -30, 30)
    ll = float(np.sum(y * eta - np.log1p(np.exp(eta))))
    coef = w[1:] / sd
    intercept = float(w[0] - np.sum(w[1:] * mu / sd))
    pred = (Z @ w) > 0
    separated = bool(0 < y.sum() < n and np.all(pred == (y > 0.5)))
    return {"intercept": intercept, "coef": coef.tolist(), "log_lik": ll, "n": int(n), "separated": separated}


def component_attribution(c, success, seed: int = 0) -> dict:
    """AUCs (|c| and c, for failure) with bootstrap CIs and the univariate logistic fit on |c|."""
    c = np.asarray(c, float)
    s = np.asarray(success, bool)
    ok = np.isfinite(c)
    c, s = c[ok], s[ok]
    out = {
        "n": int(len(c)),
        "auc_abs": bootstrap_auc(np.abs(c), ~s, seed=seed),
        "auc_signed": bootstrap_auc(c, ~s, seed=seed),
        "logistic": None,
    }
    if len(c) >= 3 and 0 < s.sum() < len(s):
        fit = logistic_fit(np.abs(c)[:, None], s)
        b0, b1 = fit["intercept"], fit["coef"][0]
        out["logistic"] = {
            "b0": b0,
            "b1_per_unit": b1,
            "c50": (-b0 / b1) if b1 < 0 else None,
            "separated": fit["separated"],
            "log_lik": fit["log_lik"],
        }
    return out


def attribution(components: dict[str, np.ndarray], success, seed: int = 0) -> dict:
    """``{"components": {name: component_attribution}, "joint_logistic": {...} | None, "decisive": name}``;
    ``decisive`` is the component with the highest ``auc_abs`` (None when no AUC is defined)."""
    s = np.asarray(success, bool)
    comps = {k: component_attribution(v, s, seed) for k, v in components.items()}
    aucs = {k: v["auc_abs"]["estimate"] for k, v in comps.items() if v["auc_abs"]["estimate"] is not None}
    joint = None
    names = [k for k in components if np.all(np.isfinite(np.asarray(components[k], float)))]
    if names and len(s) >= len(names) + 2 and 0 < s.sum() < len(s):
        X = np.abs(np.column_stack([np.asarray(components[k], float) for k in names]))
        sd = X.std(0)
        fit = logistic_fit(X, s)
        joint = {
            "per_sd": {k: float(b * d) for k, b, d in zip(names, fit["coef"], sd)},
            "separated": fit["separated"],
            "n": fit["n"],
        }
    return {"components": comps, "joint_logistic": joint, "decisive": max(aucs, key=aucs.get) if aucs else None}


def _row(label_from, label_to, m, success) -> dict:
    k, n = int(success[m].sum()), int(m.sum())
    lo, hi = wilson_interval(k, n)
    return {
        "from": label_from,
        "to": label_to,
        "n": n,
        "successes": k,
        "rate": (k / n) if n else None,
        "ci95": [lo, hi],
    }


def success_by_level(values, success, n_bins: int = 5, max_levels: int = 12) -> list[dict]:
    """Success per value of ``values`` (at most ``max_levels`` distinct values: a sweep, each its own
    row with from == to) or per quantile bin (``n_bins``), each with k, n and a Wilson 95% CI."""
    v = np.asarray(values, float)
    s = np.asarray(success, bool)
    ok = np.isfinite(v)
    v, s = v[ok], s[ok]
    if len(v) == 0:
        return []
    levels = np.unique(np.round(v, 9))
    if len(levels) <= max_levels:
        return [_row(float(x), float(x), np.isclose(v, x, atol=1e-9), s) for x in levels]
    edges = np.unique(np.quantile(v, np.linspace(0, 1, n_bins + 1)))
    rows = []
    for i in range(len(edges) - 1):
        last = i == len(edges) - 2
        m = (v >= edges[i]) & ((v <= edges[i + 1]) if last else (v < edges[i + 1]))
        rows.append(_row(float(edges[i]), float(edges[i + 1]), m, s))
    return rows
