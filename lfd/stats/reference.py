"""From trajectories to a ``Reference``: dataset, fit, prediction, wrench statistics, metrics.

Covariance convention of ``Reference.cov`` (T, 7, 7) over [p, r, d]: the rotation block is in
the tangent space at the mean R(t) as a right (body-side) perturbation, R = R(t) exp(delta),
delta in {G}-at-R(t) coordinates. The regressors work in the chart at R_ref (R = R_ref exp(r));
with R(t) = R_ref exp(r_hat(t)), exp(r_hat + e) ~ exp(r_hat) exp(J_r(r_hat) e), so
delta = J_r(r_hat) e and cov = J cov_chart J^T with J = blockdiag(I_3, J_r(r_hat), 1).
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Any

import numpy as np

from lfd.geometry import karcher_mean_so3, so3_distance, so3_exp, so3_right_jacobian
from lfd.stats.coverage import observed_times
from lfd.stats.dataset import Demos, build_demos
from lfd.stats.gmr_selection import bic_scan
from lfd.stats.regressors import DemoRegressor
from lfd.stats.wrench import wrench_statistics
from lfd.types import PoseTrajectory, Reference


def chart_cov_to_tangent(r_hat: np.ndarray, cov: np.ndarray) -> np.ndarray:
    """cov (T, 7, 7) of [p, r, d] in the R_ref chart -> rotation block at R(t) (see module doc)."""
    J = np.broadcast_to(np.eye(7), cov.shape).copy()
    J[:, 3:6, 3:6] = so3_right_jacobian(r_hat)
    out = J @ cov @ np.swapaxes(J, 1, 2)
    return 0.5 * (out + np.swapaxes(out, 1, 2))


def to_reference(t, mean, cov, R_ref, wrench_mean=None, wrench_cov=None, name: str = "") -> Reference:
    return Reference(
        t=np.asarray(t, np.float64),
        p=mean[:, :3].copy(),
        R=R_ref @ so3_exp(mean[:, 3:6]),
        d=mean[:, 6].copy(),
        cov=chart_cov_to_tangent(mean[:, 3:6], cov),
        wrench_mean=wrench_mean,
        wrench_cov=wrench_cov,
        regressor=name,
    )


def timewise_mean(demos: Demos, t: np.ndarray):
    """The demonstrations' time-wise mean at t: p and d averaged, R the Karcher mean of the trials'
    rotations at each time; also returns the resampled trials (n, T, 7)."""
    Y = demos.resample(t)  # (n, T, 7)
    ok = np.all(np.isfinite(Y), axis=2)
    cnt = np.maximum(ok.sum(0), 1)
    Y0 = np.where(ok[..., None], Y, 0.0)
    p = Y0[..., :3].sum(0) / cnt[:, None]
    d = Y0[..., 6].sum(0) / cnt
    R_i = demos.R_ref @ so3_exp(Y0[..., 3:6])  # (n, T, 3, 3); excluded samples get weight 0 below
    w = np.swapaxes(ok.astype(float), 0, 1) + 1e-300  # (T, n)
    R = karcher_mean_so3(np.swapaxes(R_i, 0, 1), weights=w)
    return p, R, d, Y


def rmse_against(p, R, d, Y: np.ndarray, R_ref: np.ndarray) -> dict[str, float]:
    """RMSE of (p (T,3), R (T,3,3), d (T,)) against resampled trials Y (n, T, 7) (NaN ignored):
    position in mm (Euclidean), rotation in deg (geodesic angle), finger distance in mm."""
    ok = np.all(np.isfinite(Y), axis=2)
    Yv = np.where(ok[..., None], Y, 0.0)
    e_p = np.linalg.norm(Yv[..., :3] - p[None], axis=-1)[ok]
    e_r = so3_distance(R[None], R_ref @ so3_exp(Yv[..., 3:6]))[ok]
    e_d = (Yv[..., 6] - d[None])[ok]
    rms = lambda e: float(np.sqrt(np.mean(e * e))) if len(e) else float("nan")  # noqa: E731
    return {"pos_mm": 1e3 * rms(e_p), "rot_deg": float(np.rad2deg(rms(e_r))), "finger_mm": 1e3 * rms(e_d)}


@dataclass
class Regression:
    reference: Reference
    gmm: dict[str, np.ndarray]
    summary: dict[str, Any]
    demos: Demos
    regressor: DemoRegressor
    chart_mean: np.ndarray  # (T, 7) the prediction in the R_ref chart
    chart_cov: np.ndarray  # (T, 7, 7)


def regress(regressor: DemoRegressor, trajectories: list[PoseTrajectory], seed: int = 0) -> Regression:
    """Build the dataset, fit, predict at the query times, add wrench statistics and metrics."""
    p = regressor.params
    demos = build_demos(trajectories, p.reference_rotation, p.align, p.dtw_max_points, p.dtw_band)
    t, coverage = observed_times(demos, demos.query_times(p.rate_hz), p.min_trials_observed, p.max_unobserved_s)
    t0 = time.perf_counter()
    regressor.fit(demos, seed=seed)
    fit_s = time.perf_counter() - t0
    t0 = time.perf_counter()
    mean, cov = regressor.predict(t)
    predict_s = time.perf_counter() - t0
    w_mean, w_cov = wrench_statistics(demos.wrench_t, demos.wrench, t, window=1.0 / p.rate_hz)
    ref = to_reference(t, mean, cov, demos.R_ref, w_mean, w_cov, regressor.name)
    pose = getattr(regressor, "pose_reference", None)  # a regressor that predicts poses (tpgmm): no chart on the way
    if pose is not None:
        ref.p, ref.R, ref.d, ref.cov = pose(t)
    p_bar, R_bar, d_bar, Y = timewise_mean(demos, t)
    gmm = regressor.model_arrays()
    gmm.setdefault("R_ref", demos.R_ref)
    summary = {
        "name": regressor.name,
        "n_components": int(regressor.n_components),
        "fit_s": round(fit_s, 4),
        "predict_s": round(predict_s, 5),
        "n_trials": len(demos.t),
        "n_samples": int(sum(len(x) for x in demos.t)),
        "n_query": len(t),
        "duration_s": round(demos.duration, 4),
        "align": p.align,
        "rmse_vs_demos": rmse_against(ref.p, ref.R, ref.d, Y, demos.R_ref),
        "rmse_vs_timewise_mean": _rmse_vs_mean(ref, p_bar, R_bar, d_bar),
        "sigma_mean": {
            "pos_mm": float(1e3 * np.sqrt(np.mean(np.trace(ref.cov[:, :3, :3], axis1=1, axis2=2)))),
            "rot_deg": float(np.rad2deg(np.sqrt(np.mean(np.trace(ref.cov[:, 3:6, 3:6], axis1=1, axis2=2))))),
            "finger_mm": float(1e3 * np.sqrt(np.mean(ref.cov[:, 6, 6]))),
        },
        "has_wrench": w_mean is not None,
        "coverage": coverage,
    }
    summary.update(getattr(regressor, "fit_report", dict)())  # optional: plugins need not have it
    return Regression(ref, gmm, summary, demos, regressor, mean, cov)


def _rmse_vs_mean(ref: Reference, p_bar, R_bar, d_bar) -> dict[str, float]:
    e_p = np.linalg.norm(ref.p - p_bar, axis=1)
    e_r = so3_distance(ref.R, R_bar)
    e_d = ref.d - d_bar
    rms = lambda e: float(np.sqrt(np.mean(e * e)))  # noqa: E731
    return {"pos_mm": 1e3 * rms(e_p), "rot_deg": float(np.rad2deg(rms(e_r))), "finger_mm": 1e3 * rms(e_d)}


def choose_k(
    trajectories: list[PoseTrajectory],
    ks=(4, 8, 12, 16, 20, 24, 32),
    reference_rotation: str = "karcher",
    align: str = "none",
    **gmr_kw,
) -> dict:
    """BIC over K for the GMM of xi = [t, p, r, d] of these trials (lfd.stats.gmr_selection.bic_scan):
    {"k": [...], "bic": [...], "best": K}. ``gmr_kw``: init, reg_covar, n_init, ... (init=time default)."""
    xi = build_demos(trajectories, reference_rotation, align).xi
    gmr_kw.setdefault("init", "time")
    return bic_scan(xi[:, 0], xi[:, 1:], ks, **gmr_kw)
