"""The registered movement-primitive regressors (kind ``regressor``): ``promp`` and ``dmp``.

Both see the dataset of :mod:`lfd.stats.regressors` (every trial's [p, r, d] over time in the chart
at R_ref) and share its :class:`~lfd.stats.regressors.CommonParams`.

* ``promp``: a probabilistic movement primitive (:mod:`lfd.stats.promp`) on the phase t / t_end.
* ``dmp``: discrete dynamic movement primitives (:mod:`lfd.stats.dmp`), the quaternion DMP for the
  rotation; mean start, goal and weights over the trials, covariance over the trials' own rollouts.
"""

from __future__ import annotations

from typing import Literal

import numpy as np
from pydantic import Field

from lfd.registry import register
from lfd.stats.dataset import FEATURES, Demos
from lfd.stats.promp import ProMP
from lfd.stats.regressors import CommonParams, DemoRegressor


class ProMPParams(CommonParams):
    n_basis: int = Field(30, ge=2, le=1000, description="Gaussian basis functions per dimension")
    width: float | None = Field(None, gt=0, description="basis width in phase units (default: centre spacing)")
    ridge: float = Field(1e-8, ge=0, description="ridge on the per-trial weight regression (x samples)")
    prior: float = Field(1e-10, ge=0, description="added to the weight covariance diagonal")
    observation_noise: bool = Field(True, description="add the residual covariance Sigma_y to the prediction")


@register("regressor", "promp", params=ProMPParams)
class ProMPRegressor(DemoRegressor):
    params: ProMPParams

    def fit(self, demos: Demos, seed: int = 0) -> ProMPRegressor:
        p = self.params
        self.R_ref = demos.R_ref
        self.promp = ProMP(p.n_basis, p.width, p.ridge, p.prior, p.observation_noise).fit(demos.t, demos.y)
        return self

    def predict(self, t: np.ndarray):
        return self.promp.predict(t)

    def model_arrays(self) -> dict[str, np.ndarray]:
        m = self.promp
        return {
            "mu_w": m.mu_w_,
            "Sigma_w": m.Sigma_w_,
            "Sigma_y": m.Sigma_y_,
            "t_end": np.array(m.t_end_),
            "R_ref": self.R_ref,
            "features": np.array(FEATURES),
        }


# ------------------------------------------------------------------------------------------------
class DMPParams(CommonParams):
    n_basis: int = Field(50, ge=2, le=1000, description="Gaussian basis functions of the forcing term per dimension")
    width: float | None = Field(
        None, gt=0, le=1, description="basis width in phase units t / tau (default: the centre spacing)"
    )
    alpha_z: float = Field(25.0, gt=0, le=1000, description="spring-damper gain of the transformation system, 1/tau")
    beta_z: float | None = Field(
        None, gt=0, le=1000, description="spring gain; default alpha_z / 4 (critically damped)"
    )
    x_end: float = Field(0.01, gt=0, lt=1, description="canonical phase left at t = tau (alpha_x = -ln x_end)")
    scaling: Literal["none", "goal"] = Field(
        "none",
        description="forcing amplitude: none, or goal - start (Ijspeert; refused where a dimension "
        "ends where it starts)",
    )
    fit: Literal["trajectory", "forcing"] = Field(
        "trajectory",
        description="weights by least squares on the trials' samples (trajectory) or on the forcing "
        "term from their numerical derivatives (forcing, Ijspeert's)",
    )
    ridge: float = Field(1e-8, ge=0, description="ridge on the weight fit, relative to the mean diagonal of B^T B")
    hold: float = Field(0.2, ge=0, le=5, description="the fit holds each trial at its goal for hold * tau after tau")
    steps: int = Field(
        2500, ge=100, le=200_000, description="integration steps per tau (exact for a piecewise-linear forcing term)"
    )
    reg: float = Field(0.0, ge=0, description="added to the covariance diagonal (SI units of [p, r, d])")
    observation_noise: bool = Field(
        True, description="add the covariance of the trials' residuals about their rollouts"
    )


@register("regressor", "dmp", params=DMPParams)
class DMPRegressor(DemoRegressor):
    params: DMPParams

    def __init__(self, params: DMPParams):
        super().__init__(params)
        # lfd.stats.dmp needs scipy.signal (about 2 s to import): loaded when a DMP is built, not on every start
        from lfd.stats.dmp import PoseDMP

        self._model = PoseDMP

    def fit(self, demos: Demos, seed: int = 0) -> DMPRegressor:
        p = self.params
        self.R_ref = demos.R_ref
        self.dmp = self._model(
            reg=p.reg,
            observation_noise=p.observation_noise,
            n_basis=p.n_basis,
            alpha_z=p.alpha_z,
            beta_z=p.beta_z,
            x_end=p.x_end,
            width=p.width,
            ridge=p.ridge,
            hold=p.hold,
            steps=p.steps,
            scaling=p.scaling,
            fit=p.fit,
        ).fit(demos.t, demos.y, demos.R_ref, demos.duration)
        return self

    def predict(self, t: np.ndarray):
        return self.dmp.predict(t)

    def model_arrays(self) -> dict[str, np.ndarray]:
        lin, rot = self.dmp.linear, self.dmp.orientation
        return {
            "weights_pd": lin.weights_,
            "start_pd": lin.starts_,
            "goal_pd": lin.goals_,
            "weights_rot": rot.dmp.weights_,
            "start_R": rot.starts_,
            "goal_R": rot.goals_,
            "Sigma_y": self.dmp.Sigma_y_,
            "tau": np.array(lin.tau_),
            "alpha_z": np.array(lin.alpha_z),
            "beta_z": np.array(lin.beta_z),
            "alpha_x": np.array(lin.alpha_x),
            "R_ref": self.R_ref,
            "features": np.array(FEATURES),
        }
