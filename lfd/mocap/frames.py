"""Task frames recovered from the markers of one trial: {B0} (the box at rest before the grasp) and {R}.

A static rigid body seen over many frames has one pose: every observation of marker m (any frame)
pairs with its layout point x_m, and one Kabsch fit over all of them is the least-squares pose. Its
uncertainty is that of a Gauss-Newton estimate, cov(xi) = s^2 (J^T J)^-1 for the right perturbation
T_true = T exp(xi), xi = [rho m, theta rad] in the body's own axes, with J = [I, -hat(x_m)] per
observation and s^2 the residuals' variance (sum r^2 / (3 n - 6)). It counts the marker noise the data
show (white noise averages out over the frames) and not a layout error common to all frames.

{B0}: the box's pose while it rests at the start. The rest ends when some box marker moves more than
``REST_MOVE`` from its median position over the first ``REST_REF_S`` seconds (a 5-frame running
median, so a noise spike does not end it); the fit uses the frames until ``REST_MARGIN_S`` before that.
{R}: the receptacle's pose is the filter's (the trajectories are expressed in it); its covariance comes
from the residuals of all its markers' observations about that pose. In {R} coordinates {R} is the
identity, and the covariance of {B0} in {R} adds {R}'s, carried by the adjoint.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from lfd.errors import InputError
from lfd.geometry import hat, se3_adjoint, se3_inv
from lfd.mocap import faults
from lfd.mocap.fit import kabsch
from lfd.types import MarkerRecording, PoseTrajectory, TaskFrames

REST_REF_S = 0.5  # s at the start over which the box is assumed at rest (the reference positions)
REST_MOVE = 0.001  # m: a box marker this far from its rest position means the box moves
REST_MARGIN_S = 0.2  # s left out before the detected motion
MIN_REST_FRAMES = 10


def static_pose_cov(X: np.ndarray, T: np.ndarray, Y: np.ndarray) -> tuple[np.ndarray, float, int]:
    """(cov (6, 6), residual rms m, observations used) of the static pose T of layout X (M, 3)
    given observations Y (N, M, 3) (NaN = not seen): s^2 (J^T J)^-1 from the residuals about T."""
    seen = np.isfinite(Y).all(-1)  # (N, M)
    n_obs = int(seen.sum())
    k, m = np.nonzero(seen)
    r = Y[k, m] - (X[m] @ T[:3, :3].T + T[:3, 3])
    dof = max(3 * n_obs - 6, 1)
    s2 = float(np.sum(r * r) / dof)
    # J^T J = sum over observations of [I, -hat(x)]^T [I, -hat(x)] (R^T R = I): by marker counts
    cnt = seen.sum(0).astype(float)
    H = np.zeros((6, 6))
    for x, c in zip(X, cnt):
        J = np.hstack([np.eye(3), -hat(x)])
        H += c * J.T @ J
    cov = s2 * np.linalg.pinv(H)
    return 0.5 * (cov + cov.T), float(np.sqrt(np.mean(np.sum(r * r, -1)))) if n_obs else float("nan"), n_obs


def fit_static(X: np.ndarray, Y: np.ndarray, name: str) -> tuple[np.ndarray, np.ndarray, float]:
    """(T (4, 4), cov (6, 6), rms m): one Kabsch fit over every observation in Y (N, M, 3)."""
    seen = np.isfinite(Y).all(-1)
    k, m = np.nonzero(seen)
    f = kabsch(X[m], Y[k, m][None])
    if len(k) < 3 or not f.ok[0] or not np.isfinite(f.T[0]).all():
        raise InputError(
            f"{name}: pose not recoverable from its markers ({len(k)} observations; "
            "expected >= 3 non-collinear markers seen)"
        )
    cov, rms, _ = static_pose_cov(X, f.T[0], Y)
    return f.T[0], cov, rms


def rest_window(dt: float, Y: np.ndarray, name: str) -> tuple[int, int]:
    """[k0, k1) frames where the body in Y (N, M, 3) rests at the start (see the module doc); dt the frame period."""
    n_ref = max(int(round(REST_REF_S / dt)), 1)
    with np.errstate(all="ignore"):
        ref = np.nanmedian(Y[:n_ref], axis=0)  # (M, 3)
        dev = np.linalg.norm(Y - ref, axis=-1)  # (N, M)
        dmax = np.nanmax(np.where(np.isfinite(dev), dev, -np.inf), axis=1)
    dmax[~np.isfinite(dmax)] = 0.0  # a frame without the markers does not end the rest
    if len(dmax) >= 5:
        pad = np.pad(dmax, 2, mode="edge")
        dmax = np.median(np.lib.stride_tricks.sliding_window_view(pad, 5), axis=1)
    moved = np.flatnonzero(dmax > REST_MOVE)
    k1 = int(moved[0]) if moved.size else len(Y)
    k1 = max(k1 - int(round(REST_MARGIN_S / dt)), 0)
    if int(np.isfinite(Y[:k1]).all(-1).any(-1).sum()) < MIN_REST_FRAMES:
        raise InputError(
            f"{name}: the box is at rest for {k1} frames at the start ({k1 * dt:.2f} s) with its "
            f"markers seen; expected >= {MIN_REST_FRAMES} frames before it moves (> {REST_MOVE * 1e3:g} mm)"
        )
    return 0, k1


def task_frames(rec: MarkerRecording, traj: PoseTrajectory, markers, units_check: str = "error") -> TaskFrames:
    """{B0} (when the markers section has box markers) and {R} of one trial, in {R} and in {W}."""
    where = faults.where(rec)
    Y0, _, _ = faults.missing_coordinates(np.asarray(rec.markers, float))  # the filter already warned
    rec = dataclasses.replace(rec, markers=Y0)
    rn, Xr = markers.receptacle_names, markers.receptacle_points()
    bodies = {"receptacle": (rn, Xr)}
    bn, Xb = markers.box_names, markers.box_points()
    if bn:
        bodies["box"] = (bn, Xb)
    rec, _ = faults.check_units(rec, bodies, units_check)
    col = {n: i for i, n in enumerate(rec.labels)}
    t = np.asarray(rec.t, float)
    Y = np.asarray(rec.markers, float)
    T_W_R = np.asarray(traj.T_W_R, float)
    cov_R, rms_R, _ = static_pose_cov(Xr, T_W_R, Y[:, [col[n] for n in rn]])
    names, T_R, T_W, cov, window, rms = ["R"], [np.eye(4)], [T_W_R], [cov_R], [[t[0], t[-1]]], [rms_R]
    if bn:
        Yb = Y[:, [col[n] for n in bn]]
        # the frame period from the filter's clock (it repaired the timestamps, if it had to)
        tt = np.asarray(traj.t, float)
        dt = float(np.median(np.diff(tt))) if len(tt) > 1 else 1.0
        k0, k1 = rest_window(dt, Yb, f"{where}: box markers {', '.join(bn)}")
        T_W_B0, cov_B0, rms_B0 = fit_static(Xb, Yb[k0:k1], f"{where}: box at rest")
        T_R_B0 = se3_inv(T_W_R) @ T_W_B0
        # the receptacle's own uncertainty, seen from {B0}: T_R_B0 = exp(-eta) ... = T_R_B0 exp(-Ad(T_B0_R) eta)
        Ad = se3_adjoint(se3_inv(T_R_B0))
        names.insert(0, "B0")
        T_R.insert(0, T_R_B0)
        T_W.insert(0, T_W_B0)
        cov.insert(0, cov_B0 + Ad @ cov_R @ Ad.T)
        window.insert(0, [t[0] + k0 * dt, t[0] + max(k1 - 1, 0) * dt])
        rms.insert(0, rms_B0)
    return TaskFrames(
        trial=rec.trial,
        names=names,
        T=np.stack(T_R),
        T_W=np.stack(T_W),
        cov=np.stack(cov),
        window=np.asarray(window, float),
        residual_rms=np.asarray(rms, float),
    )


def frames_summary(frames: list[TaskFrames]) -> dict:
    """Per frame name: how far the frames spread over the trials and their mean 1-sigma, for the summary."""
    out: dict = {}
    for j, name in enumerate(frames[0].names if frames else []):
        T = np.stack([f.T[j] for f in frames])
        C = np.stack([f.cov[j] for f in frames])
        yaw = np.degrees(np.arctan2(T[:, 1, 0], T[:, 0, 0]))
        out[name] = {
            "xy_range_mm": (1e3 * (T[:, :2, 3].max(0) - T[:, :2, 3].min(0))).round(3).tolist(),
            "yaw_range_deg": round(float(yaw.max() - yaw.min()), 3),
            "sigma_pos_um": round(float(1e6 * np.sqrt(np.mean(np.trace(C[:, :3, :3], axis1=1, axis2=2)))), 3),
            "sigma_rot_deg": round(float(np.degrees(np.sqrt(np.mean(np.trace(C[:, 3:, 3:], axis1=1, axis2=2))))), 5),
            "residual_rms_mm": round(float(1e3 * np.mean([f.residual_rms[j] for f in frames])), 4),
            "rest_s": round(float(np.mean([f.window[j, 1] - f.window[j, 0] for f in frames])), 3),
        }
    return out
