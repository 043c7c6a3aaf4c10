"""Gaussian mixture fitting and vectorised Gaussian mixture regression (GMR) on plain arrays.

Nothing here knows about poses: :class:`GaussianMixtureRegression` fits ``y(x)`` (e.g. any
time-indexed signal: x = t) by EM on standardised features (:mod:`lfd.stats.em`, or scikit-learn's)
into a :class:`lfd.stats.mixture.Mixture` (K weighted full-covariance Gaussians over D features) and
predicts through :func:`lfd.stats.mixture.condition` (for many query points at once, the conditional
mean and the *total* conditional covariance of the outputs given the inputs);
:mod:`lfd.stats.gmr_selection` chooses K by BIC and scores EM starts on held-out groups (demonstrations).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np
from pydantic import Field
from threadpoolctl import threadpool_limits

from lfd.registry import Params
from lfd.stats.em import fit_em, score_samples
from lfd.stats.mixture import Conditioner, Mixture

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
    init: Init = Field(
        "time",
        description="EM initialisation: time = K equal-count bins of the first input "
        "(deterministic), or scikit-learn's kmeans, k-means++, random_from_data",
    )
    max_iter: int = Field(200, ge=1, le=100000, description="EM iterations at most")
    tol: float = Field(1e-3, gt=0, description="EM stops when the per-sample log-likelihood gain is below this")
    em: Literal["numpy", "sklearn"] = Field(
        "numpy",
        description="EM implementation: numpy (vectorised, lfd.stats.em) or sklearn (GaussianMixture), "
        "the same algorithm",
    )
    coarse: int = Field(
        4,
        ge=1,
        description="> 1: EM first runs on every coarse-th sample and the full-data EM starts from its result; 1 = off",
    )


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
        mix, info = fit_mixture(
            Z[::coarse],
            n_components,
            reg_covar=reg_covar,
            n_init=n_init,
            init=init,
            max_iter=max_iter,
            tol=tol,
            random_state=random_state,
            time_col=time_col,
            em=em,
        )
        start, coarse_iter = (mix.weights, mix.means, mix.covariances), info.n_iter
    if start is None and init == "time":
        start = time_binned_init(Z, n_components, reg_covar, time_col)
    if em == "numpy":
        # these products are small (N x 64 at most): one BLAS thread avoids the threads' start-up and,
        # on a loaded machine, their contention
        with threadpool_limits(1, user_api="blas"):
            res = fit_em(
                Z,
                n_components,
                init=init,
                n_init=1 if start else n_init,
                reg_covar=reg_covar,
                max_iter=max_iter,
                tol=tol,
                random_state=random_state,
                start=start,
            )
        return (
            Mixture(res.weights, res.means, res.covariances),
            FitInfo(res.n_iter, res.converged, res.lower_bound, em, coarse_iter),
        )
    import warnings

    from sklearn.exceptions import ConvergenceWarning
    from sklearn.mixture import GaussianMixture

    kw = dict(
        n_components=n_components,
        covariance_type="full",
        reg_covar=reg_covar,
        max_iter=max_iter,
        tol=tol,
        random_state=random_state,
    )
    if start is not None:
        w, m, C = start
        gm = GaussianMixture(**kw, n_init=1, weights_init=w, means_init=m, precisions_init=np.linalg.inv(C))
    else:
        gm = GaussianMixture(**kw, n_init=n_init, init_params=init)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ConvergenceWarning)
        gm.fit(Z)
    return (
        Mixture(gm.weights_, gm.means_, gm.covariances_),
        FitInfo(int(gm.n_iter_), bool(gm.converged_), float(gm.lower_bound_), em, coarse_iter),
    )


class GaussianMixtureRegression:
    """GMR for any array data: fit y(x) with x (N,) or (N, Di) and y (N, Do); predict mean and cov.

    Features [x, y] are standardised before EM, so ``reg_covar`` is relative to each feature's
    spread and a constant output (zero spread) stays well posed. ``mixture`` is the fitted model in
    the data's own units; prediction is done in standardised units and mapped back.
    """

    def __init__(
        self,
        n_components: int = FIT.n_components,
        reg_covar: float = FIT.reg_covar,
        n_init: int = FIT.n_init,
        init: str = FIT.init,
        max_iter: int = FIT.max_iter,
        tol: float = FIT.tol,
        random_state: int | None = 0,
        min_scale: float = 1e-6,
        em: str = FIT.em,
        coarse: int = FIT.coarse,
    ):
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
            Z,
            self.n_components,
            reg_covar=self.reg_covar,
            n_init=self.n_init,
            init=self.init,
            max_iter=self.max_iter,
            tol=self.tol,
            random_state=self.random_state,
            em=self.em,
            coarse=self.coarse,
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
        so = s.scale[self.n_in_ :]
        if not return_cov:
            mz = self._cond(zx, return_cov=False)
            return mz * so + s.shift[self.n_in_ :]
        mz, cz = self._cond(zx)
        return mz * so + s.shift[self.n_in_ :], cz * so[:, None] * so[None, :]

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
