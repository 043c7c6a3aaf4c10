"""Choosing a GMR's size and EM start: the BIC over a list of component counts (``bic_scan``), and the
leave-one-group-out held-out likelihood (and optional error) of each initialisation candidate.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from lfd.stats.em import EMError
from lfd.stats.gmr import INITS, GaussianMixtureRegression


def bic_scan(x: np.ndarray, y: np.ndarray, ks: Sequence[int] = (2, 4, 6, 8, 10, 12, 16, 20, 24), **gmr_kw) -> dict:
    """Fit GMR for every K in ``ks``; return {"k": [...], "bic": [...], "best": K with the lowest BIC}.

    BIC = -2 log L + p log N with p = K - 1 + K D + K D (D + 1) / 2 free parameters, computed on the
    standardised data (a constant offset from the raw-unit BIC, the same for every K).
    """
    ks = [int(k) for k in ks]
    bics = [GaussianMixtureRegression(n_components=k, **gmr_kw).fit(x, y).bic() for k in ks]
    return {"k": ks, "bic": bics, "best": ks[int(np.argmin(bics))]}


# ------------------------------------------------------------------------------------------------
# choosing the initialisation by held-out likelihood
@dataclass(frozen=True)
class Candidate:
    """One EM start: an initialisation method and its random seed (None for the deterministic time bins)."""

    init: str
    seed: int | None = None

    @property
    def label(self) -> str:
        return self.init if self.seed is None else f"{self.init}/{self.seed}"


def candidates(inits: Sequence[str], restarts: int, seed: int = 0) -> list[Candidate]:
    """``time`` once (deterministic), every other init with ``restarts`` seeds seed, seed + 1, ..."""
    out: list[Candidate] = []
    for init in dict.fromkeys(inits):
        if init not in INITS:
            raise ValueError(f"init={init!r}; expected one of {', '.join(INITS)}")
        out += [Candidate(init)] if init == "time" else [Candidate(init, seed + j) for j in range(restarts)]
    return out


@dataclass
class HeldOut:
    """Leave-one-group-out scores of one candidate: per fold, the held-out mean log-likelihood
    per sample (data units) and ``error(prediction, held-out outputs)`` (a dict of floats)."""

    candidate: Candidate
    loglik: list[float]
    errors: list[dict]
    failed: str | None = None

    @property
    def mean_loglik(self) -> float:
        return float(np.mean(self.loglik)) if self.failed is None else -np.inf


def leave_one_out(
    xs: Sequence[np.ndarray], ys: Sequence[np.ndarray], cands: Sequence[Candidate], error=None, **gmr_kw
) -> list[HeldOut]:
    """For every candidate and every group i: fit on all groups but i, score group i.

    ``error(mean (N_i, Do), y_i (N_i, Do)) -> dict``: an extra held-out error of the GMR mean at the
    held-out inputs. A candidate whose EM fails on a fold (a singular covariance) scores -inf.
    """
    if len(xs) < 2:
        raise ValueError(f"leave-one-out: {len(xs)} group(s); expected at least 2")
    out = []
    for c in cands:
        res = HeldOut(c, [], [])
        for i in range(len(xs)):
            x_tr = np.concatenate([x for j, x in enumerate(xs) if j != i])
            y_tr = np.concatenate([y for j, y in enumerate(ys) if j != i])
            try:
                g = GaussianMixtureRegression(init=c.init, random_state=c.seed, n_init=1, **gmr_kw).fit(x_tr, y_tr)
            except EMError as e:
                res.failed = f"fold {i}: {e}"
                break
            res.loglik.append(float(np.mean(g.log_likelihood(xs[i], ys[i]))))
            if error is not None:
                res.errors.append(error(g.predict(xs[i], return_cov=False), np.asarray(ys[i], np.float64)))
        out.append(res)
    return out
