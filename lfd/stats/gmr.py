"""Gaussian mixture fitting and vectorised Gaussian mixture regression (GMR) on plain arrays.

Nothing here knows about poses: a :class:`Mixture` is K weighted full-covariance Gaussians over
D features, :func:`condition` gives, for many query points at once, the conditional mean and the
*total* conditional covariance of the output features given the input features, and
:class:`GaussianMixtureRegression` fits ``y(x)`` (e.g. any time-indexed signal: x = t) by EM on
standardised features (:mod:`lfd.stats.em`, or scikit-learn's) and predicts through :func:`condition`;
:func:`leave_one_out` scores EM starts (:class:`Candidate`) on held-out groups (demonstrations).

GMR (Ghahramani & Jordan 1994; Calinon 2007). For component k with blocks I (input), O (output)::

    A_k      = S_k[O,I] S_k[I,I]^-1                          regression matrix   (K, Do, Di)
    m_k(x)   = mu_k[O] + A_k (x - mu_k[I])                   component mean      (T, K, Do)
    C_k      = S_k[O,O] - A_k S_k[I,O]                       component cov       (K, Do, Do)
    h_k(x)   = w_k N(x | mu_k[I], S_k[I,I]) / sum_j ...      responsibility, in log space
    mean(x)  = sum_k h_k m_k
    cov(x)   = sum_k h_k C_k  +  sum_k h_k (m_k - mean)(m_k - mean)^T    (within + between)

Everything is batched over the T query points and the K components (no Python loop over either);
the per-component factorisations are computed once and cached (:class:`Conditioner`).
"""
from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Literal

import numpy as np
from pydantic import Field
from threadpoolctl import threadpool_limits

from lfd.registry import Params
from lfd.stats.em import EMError, fit_em, score_samples

LOG_2PI = float(np.log(2.0 * np.pi))


@dataclass
class Mixture:
    """K Gaussians over D features: weights (K,), means (K, D), covariances (K, D, D)."""

    weights: np.ndarray
    means: np.ndarray
    covariances: np.ndarray

    def __post_init__(self):
        self.weights = np.asarray(self.weights, dtype=np.float64)
        self.means = np.asarray(self.means, dtype=np.float64)
        self.covariances = np.asarray(self.covariances, dtype=np.float64)
        K, D = self.means.shape
        if self.weights.shape != (K,) or self.covariances.shape != (K, D, D):
            raise ValueError(
                f"Mixture: weights {self.weights.shape}, means {self.means.shape}, covariances "
                f"{self.covariances.shape}; expected (K,), (K, D), (K, D, D)"
            )

    @property
    def n_components(self) -> int:
        return self.means.shape[0]

    @property
    def n_features(self) -> int:
        return self.means.shape[1]

    def affine(self, shift: np.ndarray, scale: np.ndarray) -> Mixture:
        """The mixture of ``x * scale + shift`` (per-feature scaling, e.g. un-standardising)."""
        scale = np.asarray(scale, dtype=np.float64)
        return Mixture(
            self.weights.copy(),
            self.means * scale + shift,
            self.covariances * scale[:, None] * scale[None, :],
        )

    def log_pdf(self, X: np.ndarray) -> np.ndarray:
        """log p(x) of (N, D) points."""
        from scipy.special import logsumexp

        X = np.atleast_2d(np.asarray(X, dtype=np.float64))
        idx = np.arange(self.n_features)
        return logsumexp(np.log(self.weights) + _log_gauss(X, self.means, np.linalg.cholesky(self.covariances), idx), axis=1)


def _log_gauss(X: np.ndarray, means: np.ndarray, chol: np.ndarray, idx: np.ndarray) -> np.ndarray:
    """log N(X | means[:, idx], L L^T) for all points and components: (N, K)."""
    diff = X[:, None, :] - means[None, :, idx]  # (N, K, Di)
    # solve L z = diff for every component (batched triangular solve through the inverse factor)
    Linv = np.linalg.inv(chol)  # (K, Di, Di), small
    z = np.einsum("kij,nkj->nki", Linv, diff)
    logdet = 2.0 * np.sum(np.log(np.diagonal(chol, axis1=-2, axis2=-1)), axis=-1)  # (K,)
    return -0.5 * (len(idx) * LOG_2PI + logdet[None, :] + np.sum(z * z, axis=-1))


class Conditioner:
    """GMR of ``mixture`` for fixed input/output feature indices, factorisations precomputed.

    ``__call__(x)`` with x (T, Di) (or (T,) for one input feature) returns mean (T, Do), cov
    (T, Do, Do) and optionally the responsibilities h (T, K).
    """

    def __init__(self, mixture: Mixture, in_idx: Sequence[int], out_idx: Sequence[int] | None = None):
        D = mixture.n_features
        self.in_idx = np.asarray(in_idx, dtype=int).reshape(-1)
        if out_idx is None:
            out_idx = [i for i in range(D) if i not in set(self.in_idx.tolist())]
        self.out_idx = np.asarray(out_idx, dtype=int).reshape(-1)
        if len(set(self.in_idx) & set(self.out_idx)) or not len(self.in_idx) or not len(self.out_idx):
            raise ValueError(f"condition: input {self.in_idx} and output {self.out_idx} must be disjoint, non-empty")
        S = mixture.covariances
        I, O = self.in_idx, self.out_idx
        S_II = S[:, I][:, :, I]
        S_OI = S[:, O][:, :, I]
        S_OO = S[:, O][:, :, O]
        chol = np.linalg.cholesky(S_II)  # (K, Di, Di)
        self._Linv = np.linalg.inv(chol)
        S_II_inv = np.swapaxes(self._Linv, -1, -2) @ self._Linv
        self.A = S_OI @ S_II_inv  # (K, Do, Di)
        C = S_OO - self.A @ np.swapaxes(S_OI, -1, -2)
        self.C = 0.5 * (C + np.swapaxes(C, -1, -2))  # (K, Do, Do)
        self._logw = np.log(mixture.weights) - 0.5 * (
            len(I) * LOG_2PI + 2.0 * np.sum(np.log(np.diagonal(chol, axis1=-2, axis2=-1)), axis=-1)
        )  # log w_k - log normaliser of the input marginal, (K,)
        self.mu_I = mixture.means[:, I]
        self.mu_O = mixture.means[:, O]
        self._C_flat = self.C.reshape(len(self.C), -1)
        if len(I) == 1:  # one input (time): m_k(t) = b_k + a_k t, so every sum over k is a GEMM
            K, Do = self.mu_O.shape
            # centred coordinates (t - t_c, y - c_O) keep E[m m^T] - mean mean^T free of cancellation
            # from large offsets: its rounding error is ~eps * (data spread)^2, not eps * |y|^2
            self._t_c = float(mixture.weights @ self.mu_I[:, 0])
            self._c_O = mixture.weights @ self.mu_O
            a = self.A[:, :, 0]
            b = self.mu_O - self._c_O - a * (self.mu_I - self._t_c)
            self._ab = np.concatenate([b, a], axis=1)  # (K, 2 Do)
            outer = lambda u, v: (u[:, :, None] * v[:, None, :]).reshape(K, -1)  # noqa: E731
            # sum_k h_k (C_k + m_k m_k^T) = H (C + b b^T) + t H (a b^T + b a^T) + t^2 H a a^T: one
            # (T, K) @ (K, 2 Do + 3 Do^2) product gives the mean and these (small GEMMs are overhead-bound)
            self._W1 = np.concatenate([b, a, self._C_flat + outer(b, b), outer(a, b) + outer(b, a), outer(a, a)], axis=1)

    def __call__(self, x: np.ndarray, return_cov: bool = True, return_h: bool = False):
        x = np.asarray(x, dtype=np.float64)
        if x.ndim == 1:
            x = x[:, None]
        if x.shape[1] != len(self.in_idx):
            raise ValueError(f"condition: query has {x.shape[1]} input features; expected {len(self.in_idx)}")
        diff = x[:, None, :] - self.mu_I[None]  # (T, K, Di)
        if diff.shape[2] == 1:
            return self._call_1d(x[:, 0], diff[:, :, 0], return_cov, return_h)
        else:
            z = np.einsum("kij,tkj->tki", self._Linv, diff)
            m = self.mu_O[None] + np.einsum("kij,tkj->tki", self.A, diff)
        logp = self._logw[None] - 0.5 * np.sum(z * z, axis=-1)  # (T, K) log w_k N(x | ...)
        logp -= logp.max(axis=1, keepdims=True)  # log-sum-exp normalisation of the weights
        h = np.exp(logp)
        h /= h.sum(axis=1, keepdims=True)
        mean = (h[:, None, :] @ m)[:, 0]
        out = [mean]
        if return_cov:
            T, Do = mean.shape
            within = (h @ self._C_flat).reshape(T, Do, Do)
            dm = (m - mean[:, None, :]) * np.sqrt(h)[:, :, None]  # (T, K, Do)
            cov = within + np.ascontiguousarray(np.swapaxes(dm, 1, 2)) @ dm  # between components
            out.append(cov)
        if return_h:
            out.append(h)
        return tuple(out) if len(out) > 1 else out[0]

    def _responsibilities(self, z2: np.ndarray) -> np.ndarray:
        logp = self._logw[None] - 0.5 * z2  # (T, K) log w_k N(x | ...)
        logp -= logp.max(axis=1, keepdims=True)  # log-sum-exp normalisation of the weights
        h = np.exp(logp)
        h /= h.sum(axis=1, keepdims=True)
        return h

    def _call_1d(self, t, diff, return_cov, return_h):
        """One input: moments as GEMMs over the components (cov = E[m m^T] + within - mean mean^T)."""
        z = diff * self._Linv[None, :, 0, 0]
        h = self._responsibilities(z * z)
        Do = self.mu_O.shape[1]
        tc = (t - self._t_c)[:, None]
        if not return_cov:
            hab = h @ self._ab  # (T, 2 Do)
            mean = hab[:, :Do] + tc * hab[:, Do:] + self._c_O
            return (mean, h) if return_h else mean
        G = h @ self._W1
        mean = G[:, :Do] + tc * G[:, Do:2 * Do]  # centred
        out = [mean + self._c_O]
        if return_cov:
            T, q = len(t), Do * Do
            o = 2 * Do
            second = G[:, o:o + q] + tc * G[:, o + q:o + 2 * q] + (tc * tc) * G[:, o + 2 * q:]
            cov = second.reshape(T, Do, Do) - mean[:, :, None] * mean[:, None, :]
            out.append(0.5 * (cov + np.swapaxes(cov, 1, 2)))
        if return_h:
            out.append(h)
        return tuple(out) if len(out) > 1 else out[0]


def condition(mixture: Mixture, x: np.ndarray, in_idx: Sequence[int], out_idx: Sequence[int] | None = None,
              return_cov: bool = True):
    """One-shot GMR: conditional mean (T, Do) and total covariance (T, Do, Do) of ``out_idx`` given x."""
    return Conditioner(mixture, in_idx, out_idx)(x, return_cov=return_cov)


# ------------------------------------------------------------------------------------------------
# fitting
INITS = ("kmeans", "k-means++", "random_from_data", "time")
Init = Literal["kmeans", "k-means++", "random_from_data", "time"]


class MixtureFit(Params):
    """How a Gaussian mixture is fitted by EM. The one place its defaults are written: ``fit_mixture``,
    ``GaussianMixtureRegression``, ``lfd.fit_gmr`` and ``regressor=gmr`` (``GMRParams``) take theirs from here."""

    n_components: int = Field(32, ge=1, le=1024, description="K, the number of Gaussians")
    reg_covar: float = Field(1e-5, gt=0, description="added to covariance diagonals, in standardised units")
    n_init: int = Field(1, ge=1, le=100, description="EM restarts (the best likelihood kept); ignored for init=time")
    init: Init = Field("time", description="EM initialisation: time = K equal-count bins of the first input "
                       "(deterministic), or scikit-learn's kmeans, k-means++, random_from_data")
    max_iter: int = Field(200, ge=1, le=100000, description="EM iterations at most")
    tol: float = Field(1e-3, gt=0, description="EM stops when the per-sample log-likelihood gain is below this")
    em: Literal["numpy", "sklearn"] = Field(
        "numpy", description="EM implementation: numpy (vectorised, lfd.stats.em) or sklearn (GaussianMixture), "
        "the same algorithm")
    coarse: int = Field(4, ge=1, description="> 1: EM first runs on every coarse-th sample and the full-data EM "
                        "starts from its result; 1 = off")


FIT = MixtureFit()  # the defaults, for the functions' signatures
EMS = ("numpy", "sklearn")


@dataclass
class Standardiser:
    """Per-feature ``z = (x - shift) / scale``; constant features get ``scale = min_scale``."""

    shift: np.ndarray
    scale: np.ndarray

    @classmethod
    def fit(cls, X: np.ndarray, min_scale: float = 1e-6) -> Standardiser:
        X = np.asarray(X, dtype=np.float64)
        return cls(X.mean(axis=0), np.maximum(X.std(axis=0), min_scale))

    def __call__(self, X: np.ndarray) -> np.ndarray:
        return (np.asarray(X, dtype=np.float64) - self.shift) / self.scale


def time_binned_init(Z: np.ndarray, K: int, reg_covar: float, col: int = 0):
    """Initial (weights, means, covariances) from K equal-count bins of column ``col`` (time)."""
    order = np.argsort(Z[:, col], kind="stable")
    bins = np.array_split(order, K)
    if min(len(b) for b in bins) < 2:
        raise ValueError(f"time-binned init: {len(Z)} samples are too few for {K} components")
    D = Z.shape[1]
    means = np.stack([Z[b].mean(axis=0) for b in bins])
    covs = np.stack([np.cov(Z[b], rowvar=False).reshape(D, D) + reg_covar * np.eye(D) for b in bins])
    weights = np.array([len(b) for b in bins], dtype=np.float64) / len(Z)
    return weights, means, covs


@dataclass
class FitInfo:
    """How EM ended: iterations, whether |change| < tol was reached, the last mean log-likelihood."""

    n_iter: int
    converged: bool
    lower_bound: float
    em: str
    coarse_iter: int = 0  # iterations of the coarse stage on every ``coarse``-th sample (0: none)


def fit_mixture(
    Z: np.ndarray,
    n_components: int = FIT.n_components,
    *,
    reg_covar: float = FIT.reg_covar,
    n_init: int = FIT.n_init,
    init: str = FIT.init,
    max_iter: int = FIT.max_iter,
    tol: float = FIT.tol,
    random_state: int | None = 0,
    time_col: int = 0,
    em: str = FIT.em,
    coarse: int = FIT.coarse,
    start: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None,
):
    """EM with full covariances on already standardised data Z (N, D): ``em="numpy"``
    (:mod:`lfd.stats.em`, vectorised) or ``"sklearn"`` (scikit-learn ``GaussianMixture``); both run
    the same algorithm from the same initialisations.

    Returns (Mixture in Z units, FitInfo). ``init="time"`` starts from K equal-count time bins
    (deterministic, so ``n_init`` is then ignored). ``coarse`` > 1: EM first runs to convergence on
    every ``coarse``-th sample (an iteration there costs 1 / coarse), and the full-data EM starts from
    that result, which needs fewer full iterations. ``start`` = (weights, means, covariances)
    overrides ``init``.
    """
    if init not in INITS:
        raise ValueError(f"init={init!r}; expected one of {', '.join(INITS)}")
    if em not in EMS:
        raise ValueError(f"em={em!r}; expected one of {', '.join(EMS)}")
    Z = np.asarray(Z, dtype=np.float64)
    if Z.ndim != 2 or len(Z) < 2 * n_components:
        raise ValueError(f"fit_mixture: data shape {Z.shape}; expected (N, D) with N >= 2 K = {2 * n_components}")
    coarse_iter = 0
    if start is None and coarse > 1 and len(Z) // coarse >= (Z.shape[1] + 1) * n_components:
        mix, info = fit_mixture(Z[::coarse], n_components, reg_covar=reg_covar, n_init=n_init, init=init,
                                max_iter=max_iter, tol=tol, random_state=random_state, time_col=time_col, em=em)
        start, coarse_iter = (mix.weights, mix.means, mix.covariances), info.n_iter
    if start is None and init == "time":
        start = time_binned_init(Z, n_components, reg_covar, time_col)
    if em == "numpy":
        # these products are small (N x 64 at most): one BLAS thread avoids the threads' start-up and,
        # on a loaded machine, their contention
        with threadpool_limits(1, user_api="blas"):
            res = fit_em(Z, n_components, init=init, n_init=1 if start else n_init, reg_covar=reg_covar,
                         max_iter=max_iter, tol=tol, random_state=random_state, start=start)
        return (Mixture(res.weights, res.means, res.covariances),
                FitInfo(res.n_iter, res.converged, res.lower_bound, em, coarse_iter))
    import warnings

    from sklearn.exceptions import ConvergenceWarning
    from sklearn.mixture import GaussianMixture

    kw = dict(n_components=n_components, covariance_type="full", reg_covar=reg_covar, max_iter=max_iter,
              tol=tol, random_state=random_state)
    if start is not None:
        w, m, C = start
        gm = GaussianMixture(**kw, n_init=1, weights_init=w, means_init=m, precisions_init=np.linalg.inv(C))
    else:
        gm = GaussianMixture(**kw, n_init=n_init, init_params=init)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ConvergenceWarning)
        gm.fit(Z)
    return (Mixture(gm.weights_, gm.means_, gm.covariances_),
            FitInfo(int(gm.n_iter_), bool(gm.converged_), float(gm.lower_bound_), em, coarse_iter))


class GaussianMixtureRegression:
    """GMR for any array data: fit y(x) with x (N,) or (N, Di) and y (N, Do); predict mean and cov.

    Features [x, y] are standardised before EM, so ``reg_covar`` is relative to each feature's
    spread and a constant output (zero spread) stays well posed. ``mixture`` is the fitted model in
    the data's own units; prediction is done in standardised units and mapped back.
    """

    def __init__(self, n_components: int = FIT.n_components, reg_covar: float = FIT.reg_covar,
                 n_init: int = FIT.n_init, init: str = FIT.init, max_iter: int = FIT.max_iter, tol: float = FIT.tol,
                 random_state: int | None = 0, min_scale: float = 1e-6, em: str = FIT.em, coarse: int = FIT.coarse):
        self.n_components, self.reg_covar, self.n_init, self.init = n_components, reg_covar, n_init, init
        self.max_iter, self.tol, self.random_state, self.min_scale = max_iter, tol, random_state, min_scale
        self.em, self.coarse = em, coarse

    @staticmethod
    def _features(x: np.ndarray, y: np.ndarray) -> np.ndarray:
        x = np.asarray(x, dtype=np.float64)
        x = x[:, None] if x.ndim == 1 else x
        y = np.asarray(y, dtype=np.float64)
        y = y[:, None] if y.ndim == 1 else y
        if len(x) != len(y):
            raise ValueError(f"GMR: {len(x)} inputs but {len(y)} outputs")
        return np.concatenate([x, y], axis=1), x.shape[1]

    def fit(self, x: np.ndarray, y: np.ndarray) -> GaussianMixtureRegression:
        X, self.n_in_ = self._features(x, y)
        if not np.all(np.isfinite(X)):
            raise ValueError("GMR.fit: data contain NaN or inf")
        self.scaler_ = Standardiser.fit(X, self.min_scale)
        Z = self.scaler_(X)
        self.mixture_z_, self.info_ = fit_mixture(
            Z, self.n_components, reg_covar=self.reg_covar, n_init=self.n_init, init=self.init,
            max_iter=self.max_iter, tol=self.tol, random_state=self.random_state, em=self.em, coarse=self.coarse,
        )
        self._cond = Conditioner(self.mixture_z_, range(self.n_in_))
        self._Z = Z  # kept for bic()
        return self

    @property
    def mixture(self) -> Mixture:
        """The fitted mixture in the units of [x, y]."""
        return self.mixture_z_.affine(self.scaler_.shift, self.scaler_.scale)

    def predict(self, x: np.ndarray, return_cov: bool = True):
        x = np.asarray(x, dtype=np.float64)
        x = x[:, None] if x.ndim == 1 else x
        s = self.scaler_
        zx = (x - s.shift[: self.n_in_]) / s.scale[: self.n_in_]
        so = s.scale[self.n_in_:]
        if not return_cov:
            mz = self._cond(zx, return_cov=False)
            return mz * so + s.shift[self.n_in_:]
        mz, cz = self._cond(zx)
        return mz * so + s.shift[self.n_in_:], cz * so[:, None] * so[None, :]

    def responsibilities(self, x: np.ndarray) -> np.ndarray:
        x = np.asarray(x, dtype=np.float64)
        x = x[:, None] if x.ndim == 1 else x
        zx = (x - self.scaler_.shift[: self.n_in_]) / self.scaler_.scale[: self.n_in_]
        return self._cond(zx, return_cov=False, return_h=True)[1]

    def log_likelihood(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        """log p(x, y) (N,) of samples under the fitted joint density, in the data's own units."""
        X, _ = self._features(x, y)
        m = self.mixture_z_
        return score_samples(self.scaler_(X), m.weights, m.means, m.covariances) - np.sum(np.log(self.scaler_.scale))

    def score(self) -> float:
        """Mean log-likelihood per sample of the training data, standardised units (sklearn's score)."""
        m = self.mixture_z_
        return float(np.mean(score_samples(self._Z, m.weights, m.means, m.covariances)))

    def bic(self) -> float:
        """BIC of the fit on its (standardised) training data (lower is better)."""
        N, D = self._Z.shape
        K = self.n_components
        n_params = K - 1 + K * D + K * D * (D + 1) / 2
        return float(-2.0 * self.score() * N + n_params * np.log(N))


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


def leave_one_out(xs: Sequence[np.ndarray], ys: Sequence[np.ndarray], cands: Sequence[Candidate],
                  error=None, **gmr_kw) -> list[HeldOut]:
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
