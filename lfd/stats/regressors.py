"""The regressors' contract and the registered regressors ``gmr`` (the paper's) and ``baseline`` (kind
``regressor``).

Every regressor sees the same dataset (:mod:`lfd.stats.dataset`: [p, r, d] over time, r in the
chart at R_ref) and answers ``predict(t) -> (mean (T, 7), cov (T, 7, 7))`` of [p, r, d] in that
chart; :mod:`lfd.stats.reference` turns this into a ``Reference``. Shared options (query rate,
reference rotation, time alignment) are in :class:`CommonParams`, the base class is
:class:`DemoRegressor`. The movement primitives ``promp`` and ``dmp`` are in
:mod:`lfd.stats.primitive_regressors`, ``tpgmm`` in :mod:`lfd.stats.tpgmm`, ``oracle`` in
:mod:`lfd.stats.oracle`.

* ``gmr``: GMM over xi = [t, p, r, d] (EM on standardised features, full covariances; the start
  chosen by leave-one-demonstration-out held-out likelihood), then GMR of [p, r, d] given t
  (:mod:`lfd.stats.gmr`, :mod:`lfd.stats.gmr_selection`, :mod:`lfd.stats.em`).
* ``baseline``: each trial linearly time-normalised to the common duration, then the time-wise
  mean and the (ddof = 1) covariance across trials, linearly interpolated between grid times.
"""

from __future__ import annotations

import time
from typing import Literal

import numpy as np
from pydantic import Field, field_validator

from lfd.errors import InputError
from lfd.geometry import so3_distance, so3_exp
from lfd.limits import check_samples_per_component
from lfd.registry import Params, register
from lfd.stats.dataset import FEATURES, Demos
from lfd.stats.gmr import GaussianMixtureRegression, Init, MixtureFit
from lfd.stats.gmr_selection import HeldOut, candidates, leave_one_out
from lfd.stats.wrench import timewise_stats

MAX_CANDIDATES = 8  # EM starts compared by held-out likelihood (each: one fit per demonstration)


class CommonParams(Params):
    rate_hz: float = Field(
        100.0,
        gt=0,
        le=1000,
        description="query rate of the reference over the common duration, Hz (at most the 1 kHz control rate)",
    )
    reference_rotation: Literal["karcher", "first", "identity"] = Field(
        "karcher", description="chart centre R_ref of r = log(R_ref^T R)"
    )
    align: Literal["none", "phase", "dtw"] = Field(
        "none", description="time alignment: none (time-indexed, the paper's), phase (linear), dtw"
    )
    dtw_max_points: int = Field(
        400,
        ge=10,
        le=5000,
        description="DTW subsamples each trial to at most this many points "
        "(an n x n cost matrix per pair: 200 MB at 5000)",
    )
    dtw_band: float | None = Field(0.25, gt=0, le=1, description="Sakoe-Chiba band as a fraction of the duration")
    figures: bool = Field(True, description="write the regression figures")
    min_trials_observed: int = Field(
        2,
        ge=1,
        le=1000,
        description="fewest trials that must observe the gripper "
        "at a reference time (capped at the number of trials): one trial alone is no mean",
    )
    max_unobserved_s: float = Field(
        0.5,
        ge=0,
        le=60,
        description="longest stretch observed by fewer trials that "
        "the regression bridges, s; longer ones at the start or inside are refused",
    )


class DemoRegressor:
    """Base class: ``fit(demos, seed)``, ``predict(t)``, ``model_arrays()``."""

    def __init__(self, params: CommonParams):
        self.params = params

    @property
    def name(self) -> str:
        """The registered name (``regressor=NAME``)."""
        return self.params.name  # type: ignore[attr-defined]

    @property
    def n_components(self) -> int:
        """K of a mixture model (0: not a mixture), for the run's summary."""
        return 0

    def fit(self, demos: Demos, seed: int = 0) -> DemoRegressor:
        """Fit on the dataset (every trial's [p, r, d] over time in the chart at R_ref); returns self."""
        raise NotImplementedError

    def predict(self, t: np.ndarray):
        """(mean (T, 7), cov (T, 7, 7)) of [p, r, d] at the times t (T,) s."""
        raise NotImplementedError

    def model_arrays(self) -> dict[str, np.ndarray]:
        """The model's parameters as arrays (the stage's ``gmm`` artefact, plus R_ref)."""
        return {}

    def fit_report(self) -> dict:
        """Facts about the last fit for the stage's summary (merged into its ``regressor`` section)."""
        return {}


# ------------------------------------------------------------------------------------------------


class GMRParams(MixtureFit, CommonParams):
    """``regressor=gmr``: the EM fit (``MixtureFit``: K, initialisation, tolerance ...) and the choice of its start.

    ``n_components`` is at most samples / 9 (the paper's 16 is kept by ``+experiment=paper`` and
    ``scale=paper``); ``init`` and ``n_init`` apply when ``select`` is off (each candidate is one start).
    """

    select: bool = Field(
        True,
        description="choose the EM start among select_inits x select_restarts by the held-out "
        "log-likelihood, leaving out one demonstration at a time, then refit on all demonstrations",
    )
    select_inits: list[Init] = Field(
        ["time", "k-means++"], min_length=1, description="candidate initialisations (time counts once)"
    )
    select_restarts: int = Field(1, ge=1, description="seeds per random initialisation")

    @field_validator("select_restarts")
    @classmethod
    def _bounded(cls, v: int, info):
        inits = info.data.get("select_inits") or []
        n = sum(1 if i == "time" else v for i in dict.fromkeys(inits))
        if n > MAX_CANDIDATES:
            raise ValueError(
                f"select_inits {list(dict.fromkeys(inits))} x select_restarts {v} gives {n} candidates; "
                f"expected at most {MAX_CANDIDATES} (each costs one EM fit per demonstration)"
            )
        return v


def pose_errors(mean: np.ndarray, y: np.ndarray) -> dict[str, float]:
    """RMSE of a predicted [p, r, d] (N, 7) against samples y (N, 7) in the same chart: position mm
    (Euclidean), rotation deg (geodesic angle; the chart centre cancels), finger distance mm."""
    rms = lambda e: float(np.sqrt(np.mean(e * e)))  # noqa: E731
    return {
        "pos_mm": 1e3 * rms(np.linalg.norm(mean[:, :3] - y[:, :3], axis=1)),
        "rot_deg": float(np.rad2deg(rms(so3_distance(so3_exp(mean[:, 3:6]), so3_exp(y[:, 3:6]))))),
        "finger_mm": 1e3 * rms(mean[:, 6] - y[:, 6]),
    }


@register("regressor", "gmr", params=GMRParams)
class GMRRegressor(DemoRegressor):
    params: GMRParams

    @property
    def n_components(self) -> int:
        return self.params.n_components

    def fit(self, demos: Demos, seed: int = 0) -> GMRRegressor:
        p = self.params
        xi = demos.xi
        check_samples_per_component(len(xi), p.n_components)
        self.R_ref = demos.R_ref
        kw = dict(
            n_components=p.n_components, reg_covar=p.reg_covar, max_iter=p.max_iter, tol=p.tol, em=p.em, coarse=p.coarse
        )
        init, random_state, n_init = p.init, seed, p.n_init
        self.selection_: list[HeldOut] | None = None
        self.select_s_ = 0.0
        if p.select and len(demos.t) >= 2:
            # every fold fits on all demonstrations but one
            check_samples_per_component(
                len(xi) - max(len(t) for t in demos.t),
                p.n_components,
                where="regressor.select: leaving one demonstration out, n_components",
            )
            t0 = time.perf_counter()
            self.selection_ = leave_one_out(
                demos.t, demos.y, candidates(p.select_inits, p.select_restarts, seed), error=pose_errors, **kw
            )
            self.select_s_ = time.perf_counter() - t0
            best = max(self.selection_, key=lambda h: h.mean_loglik)
            if best.failed:
                raise InputError(
                    f"regressor.select_inits: EM failed for every candidate ({best.failed}); "
                    "expected a larger regressor.reg_covar or fewer regressor.n_components"
                )
            self.chosen_ = best
            init, random_state, n_init = best.candidate.init, best.candidate.seed, 1
        self.gmr = GaussianMixtureRegression(init=init, random_state=random_state, n_init=n_init, **kw).fit(
            xi[:, 0], xi[:, 1:]
        )
        return self

    def predict(self, t: np.ndarray):
        return self.gmr.predict(t)

    def fit_report(self) -> dict:
        """EM and start-selection facts for the stage's summary."""
        info = self.gmr.info_
        out: dict = {
            "em": info.em,
            "init": self.gmr.init,
            "n_iter": info.n_iter,
            "coarse_iter": info.coarse_iter,
            "converged": info.converged,
            "train_loglik_z": round(self.gmr.score(), 6),
        }
        if self.selection_ is not None:
            best = self.chosen_
            n = len(best.errors)
            out["selection"] = {
                "by": "held-out log-likelihood per sample, leave one demonstration out (xi units)",
                "chosen": best.candidate.label,
                "seconds": round(self.select_s_, 4),
                "candidates": {
                    h.candidate.label: (round(h.mean_loglik, 4) if h.failed is None else h.failed)
                    for h in self.selection_
                },
            }
            out["held_out"] = {
                "loglik_per_sample": round(best.mean_loglik, 4),
                **{k: float(np.mean([e[k] for e in best.errors])) for k in best.errors[0]},
                "n_folds": n,
            }
        elif self.params.select:
            out["selection"] = {"skipped": "one demonstration: none to leave out", "chosen": self.gmr.init}
        return out

    def model_arrays(self) -> dict[str, np.ndarray]:
        mix = self.gmr.mixture
        return {
            "weights": mix.weights,
            "means": mix.means,
            "covariances": mix.covariances,
            "R_ref": self.R_ref,
            "shift": self.gmr.scaler_.shift,
            "scale": self.gmr.scaler_.scale,
            "features": np.array(FEATURES),
            "converged": np.array(bool(self.gmr.info_.converged)),
            "n_iter": np.array(int(self.gmr.info_.n_iter)),
        }

    @property
    def mixture(self):
        return self.gmr.mixture


# ------------------------------------------------------------------------------------------------
class BaselineParams(CommonParams):
    reg: float = Field(0.0, ge=0, description="added to the covariance diagonal (SI units of [p, r, d])")


@register("regressor", "baseline", params=BaselineParams)
class BaselineRegressor(DemoRegressor):
    """Time-normalised mean and spread: no model beyond linear time normalisation."""

    params: BaselineParams

    def fit(self, demos: Demos, seed: int = 0) -> BaselineRegressor:
        D = demos.duration
        self.R_ref = demos.R_ref
        self.t_grid = demos.query_times(self.params.rate_hz)
        # every trial stretched (linear phase) onto [0, D]
        stretched = Demos(
            demos.trials,
            [t * (D / t[-1]) for t in demos.t],
            demos.y,
            demos.R_ref,
            demos.wrench_t,
            demos.wrench,
            [g * (D / t[-1]) for g, t in zip(demos.t_gaps, demos.t)],
        )
        mean, cov = timewise_stats(stretched.resample(self.t_grid))
        # fill times where no trial had data (inside every trial's gap) by interpolation
        ok = np.all(np.isfinite(mean), axis=1)
        if not ok.all():
            for k in range(7):
                mean[~ok, k] = np.interp(self.t_grid[~ok], self.t_grid[ok], mean[ok, k])
            cf = cov.reshape(len(cov), -1)
            for k in range(49):
                cf[~ok, k] = np.interp(self.t_grid[~ok], self.t_grid[ok], cf[ok, k])
        self.mean, self.cov = mean, cov + self.params.reg * np.eye(7)
        return self

    def predict(self, t: np.ndarray):
        t = np.asarray(t, np.float64)
        tg = self.t_grid
        if len(tg) == 1:
            return np.repeat(self.mean, len(t), 0), np.repeat(self.cov, len(t), 0)
        i = np.clip(np.searchsorted(tg, t, side="right") - 1, 0, len(tg) - 2)
        a = np.clip((t - tg[i]) / (tg[i + 1] - tg[i]), 0.0, 1.0)
        mean = self.mean[i] * (1 - a)[:, None] + self.mean[i + 1] * a[:, None]
        cov = self.cov[i] * (1 - a)[:, None, None] + self.cov[i + 1] * a[:, None, None]
        return mean, cov

    def model_arrays(self) -> dict[str, np.ndarray]:
        return {
            "t": self.t_grid,
            "mean": self.mean,
            "cov": self.cov,
            "R_ref": self.R_ref,
            "features": np.array(FEATURES),
        }
