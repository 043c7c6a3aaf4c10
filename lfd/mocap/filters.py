"""Pose filters (registry kind ``filter``): labelled markers in {W} -> gripper pose in {R}.

Every filter shares one processing chain (``PoseFilter.process``); an implementation supplies the
per-frame pose fit (``fit``) and optionally a temporal step (``smooth``):

1. shapes and configured labels checked; timestamps repaired or refused (``timestamps``);
   millimetres-vs-metres caught from the rigid bodies' size (``units_check``);
2. {R} from the receptacle's own markers: per-marker median over the trial (static), robust fit;
3. gripper markers cleaned (``lfd.mocap.robust``): swapped labels fixed, ghosts/outliers whose
   residual exceeds ``outlier_mm`` rejected, frames with no consistent subset dropped;
   with coupled fingers the midpoint of F1 and F2 is a rigid point of {G} next to the grasp centre:
   ``finger_midpoint: auto`` estimates it from a first fit, checks that it does not move in {G},
   and adds it as a 5th body point (weight 2) -- this halves the position error of the {G} origin,
   which otherwise sits 0.1-0.18 m (a long lever arm) from the body markers;
4. the filter's fit, on any subset of >= 3 non-collinear markers per frame;
5. gaps (frames without a pose) filled by SE(3) interpolation up to ``max_gap_s``; longer gaps
   get finite (interpolated / held) values but ``valid = False``;
6. the filter's smoothing over each contiguous valid segment;
7. finger distance d_G = |F1 - F2| - finger_marker_offset (finger markers that leave their line
   in {G} are rejected, gaps filled the same way); T_R_G = T_W_R^-1 T_W_G.

Implementations:

* ``se3_dls`` -- after Phan et al. (Sensors 2020, "A complementary filter design on SE(3) ..."):
  damped least squares on SE(3). Per frame, damped Gauss-Newton steps (Levenberg-Marquardt
  damping ``damping`` times the normal matrix' diagonal) with the rotation updated through the
  exponential map, per-marker weights (``markers.weights``) times Huber weights (``huber_mm``),
  warm-started from the previous frame's pose. The frames are solved together: the closed-form
  pose of every frame is computed at once and frame k starts from frame k-1's (the pose a
  sequential filter would have converged to there); then all frames take their Gauss-Newton steps
  as one batch until each has converged (|delta| < 1e-10) or ``iterations`` is reached. Then a
  zero-phase Butterworth smoothing on SO(3) x R^3 (``lfd.mocap.smoothing``): ``smoothing.order``
  1 is the paper's first-order filter; the default is order 2 at 6 Hz: on the synthetic world
  both are within 0.01 mm / 0.01 deg of each other, and the
  flatter pass band of order 2 keeps real motion better (amplitude lost at 1 Hz: 0.08 % against
  2.7 % for order 1).
* ``kabsch`` -- the closed-form weighted SVD fit per frame (Kabsch/Umeyama), batched; no smoothing.
"""

from __future__ import annotations

import dataclasses
import time
from typing import Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, Field

from lfd.errors import InputError
from lfd.geometry import interp_se3, se3_inv, so3_distance, transform_points
from lfd.mocap import faults
from lfd.mocap.fit import Fit, gauss_newton, kabsch
from lfd.mocap.gaps import fill_poses, fill_scalar, runs
from lfd.mocap.robust import clean_markers
from lfd.mocap.smoothing import smooth_poses, smooth_scalar
from lfd.registry import Params, register
from lfd.types import MarkerRecording, PoseTrajectory


class FilterParams(Params):
    max_gap_s: float = Field(
        0.3, ge=0, le=60, description="longest gap filled by SE(3) interpolation, s (a minute unseen is no occlusion)"
    )
    outlier_mm: float = Field(2.0, gt=0, description="marker residual above which it is an outlier/ghost, mm")
    fix_swaps: bool = Field(True, description="detect and undo swapped gripper-marker labels")
    timestamps: Literal["repair", "refuse"] = Field("repair", description="non-monotonic/duplicated timestamps")
    units_check: Literal["error", "fix", "off"] = Field("error", description="rigid body 1000x/0.001x its size")
    interp: Literal["decoupled", "geodesic"] = Field("decoupled", description="SE(3) gap interpolation")
    finger_midpoint: Literal["auto", "off"] = Field(
        "auto", description="auto: use the finger markers' midpoint as a 5th body point when it is rigid in {G}"
    )
    figures: bool = Field(True, description="write the stage's figures")


class SmoothingParams(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)
    cutoff_hz: float = Field(6.0, gt=0, le=1000, description="Butterworth cutoff, Hz (forward-backward: -6 dB here)")
    order: int = Field(2, ge=1, le=8, description="1 = first-order low-pass (the paper)")


class Se3DlsParams(FilterParams):
    iterations: int = Field(10, ge=1, le=100, description="max Gauss-Newton steps per frame")
    damping: float = Field(1e-6, ge=0, description="Marquardt damping: adds damping * diag(J^T W J)")
    huber_mm: float | None = Field(1.0, gt=0, description="Huber threshold on marker residuals, mm (null: L2)")
    smoothing: SmoothingParams | None = Field(default_factory=SmoothingParams, description="null: no smoothing")


class PoseFilter:
    """Base class: the shared processing chain. Subclasses implement ``fit`` (and ``smooth``)."""

    def __init__(self, params: FilterParams):
        self.params = params

    # --- hooks ------------------------------------------------------------------------------
    def fit(self, t: np.ndarray, X: np.ndarray, Y: np.ndarray, w: np.ndarray, closed: Fit | None = None) -> Fit:
        """Per-frame pose of the body (model ``X`` (M,3)) from ``Y`` (N,M,3) in {W}, weights ``w`` (M,).

        ``closed``: the closed-form (Kabsch) fit of the same data, already computed by the chain.
        """
        raise NotImplementedError

    def smooth(self, t: np.ndarray, T: np.ndarray, segments: list[tuple[int, int]]) -> np.ndarray:
        """Poses T (N, 4, 4) at times t (N,) s smoothed within each [start, stop) segment; default: as they are."""
        return T

    def smooth_scalar(self, t: np.ndarray, x: np.ndarray, segments: list[tuple[int, int]]) -> np.ndarray:
        """A scalar signal x (N,) (the finger distance, m) smoothed like :meth:`smooth`; default: as it is."""
        return x

    # --- the chain ---------------------------------------------------------------------------
    def process(self, rec: MarkerRecording, markers) -> tuple[PoseTrajectory, dict]:
        """One trial -> (PoseTrajectory in {R}, quality report dict)."""
        p = self.params
        t_start = time.perf_counter()
        thr = p.outlier_mm * 1e-3
        faults.check_shapes(rec)
        # non-finite / implausible coordinates and wrench samples -> missing (a reader did it already
        # for files; in-memory recordings meet the same boundary here)
        rec, cnotes, n_implausible = faults.clean_coordinates(rec)
        wt, w, wnotes = faults.clean_wrench(rec.wrench_t, rec.wrench, faults.where(rec))
        if wnotes:
            rec = dataclasses.replace(rec, wrench_t=wt, wrench=w)
        faults.check_labels(rec, markers.all_names)
        rec, notes = faults.repair_timestamps(rec, p.timestamps)
        notes = cnotes + wnotes + notes
        gn, rn = markers.gripper_names, markers.receptacle_names
        Xg, Xr = markers.gripper_points(), markers.receptacle_points()
        rec, unotes = faults.check_units(rec, {"gripper": (gn, Xg), "receptacle": (rn, Xr)}, p.units_check)
        notes += unotes
        t = np.asarray(rec.t, float)
        Y = np.asarray(rec.markers, float)
        col = {n: i for i, n in enumerate(rec.labels)}

        T_W_R, rec_info = fit_receptacle(
            Xr, Y[:, [col[n] for n in rn]], markers.weight_of(rn), thr, faults.where(rec), rn
        )

        wg = markers.weight_of(gn)
        Yg, crep, closed = clean_markers(Xg, Y[:, [col[n] for n in gn]], wg, thr, p.fix_swaps, gn)
        F_all = Y[:, [col[n] for n in markers.fingers]]
        mid_info = {"used": False}
        if p.finger_midpoint == "auto":
            m_G, mid_info = finger_midpoint(closed, F_all, thr)
            if m_G is not None:  # a 5th body point near the grasp centre: refit with it
                Xg = np.vstack([Xg, m_G])
                wg = np.append(wg, 2.0 * wg.mean())  # the mean of two markers: half the variance
                Ym = np.concatenate([Yg, F_all.mean(1)[:, None]], 1)
                Yg, crep2, closed = clean_markers(Xg, Ym, wg, thr, False, [*gn, "finger midpoint"])
                crep.rejected = crep.rejected | crep2.rejected[:, : len(gn)]
                crep.frame_rejected |= crep2.frame_rejected
                mid_info["rejected"] = int(crep2.rejected[:, -1].sum())
        fit = self.fit(t, Xg, Yg, wg, closed)
        # a pose that is not finite is no pose (a gap), never a NaN that the smoothing spreads
        fit.ok = fit.ok & np.isfinite(fit.T).all(axis=(1, 2))
        T_W_G, filled, valid = fill_poses(t, fit.T, fit.ok, p.max_gap_s, p.interp)

        # fingers: expressed in {G}, the markers stay on a line along x; reject what leaves it
        F = Y[:, [col[n] for n in markers.fingers]]  # (N, 2, 3)
        F_G = transform_points(se3_inv(T_W_G)[:, None], F)
        yz = F_G[..., 1:]
        med = np.nanmedian(yz, axis=0) if np.isfinite(yz).any() else np.zeros((2, 2))
        off = np.linalg.norm(yz - med, axis=-1)
        f_bad = np.isfinite(off) & (off > 2 * thr)
        F = np.where(f_bad[..., None], np.nan, F)
        d_raw = np.linalg.norm(F[:, 0] - F[:, 1], axis=-1) - markers.finger_marker_offset
        d_G, d_filled, d_valid = fill_scalar(t, d_raw, p.max_gap_s)

        segs = runs(valid)
        T_W_G = self.smooth(t, T_W_G, segs)
        d_G = self.smooth_scalar(t, d_G, runs(valid & d_valid))
        T_R_G = se3_inv(T_W_R) @ T_W_G
        valid_all = valid & d_valid & np.isfinite(T_R_G).all(axis=(1, 2))
        traj = PoseTrajectory(
            trial=rec.trial,
            t=t,
            p_R_G=T_R_G[:, :3, 3].copy(),
            R_R_G=T_R_G[:, :3, :3].copy(),
            d_G=d_G,
            n_markers=np.isfinite(Yg[:, : len(gn)]).all(-1).sum(-1).astype(np.int64),  # body markers only
            residual_rms=fit.residual_rms,
            filled=filled,
            valid=valid_all,
            T_W_R=T_W_R,
            wrench_t=rec.wrench_t,
            wrench=rec.wrench,
        )
        report = {
            "trial": rec.trial,
            "source": rec.source,
            "frames_total": int(t.size),
            "frames_fitted": int(fit.ok.sum()),
            "frames_filled": int(filled.sum()),
            "frames_rejected": int((~valid_all).sum()),
            "finger_frames_filled": int(d_filled.sum()),
            "finger_markers_rejected": int(f_bad.sum()),
            "residual_rms_mm_median": _nanmedian(fit.residual_rms) * 1e3,
            "residual_rms_mm_p95": _nanpct(fit.residual_rms, 95) * 1e3,
            "markers_seen_mean": float(np.isfinite(Yg[:, : len(gn)]).all(-1).sum(-1).mean()),
            "gn_iterations": int(fit.iterations),
            "receptacle": rec_info,
            "finger_midpoint": mid_info,
            "coordinates_set_missing": int(n_implausible),
            "notes": notes,
            "units_note": rec.units_note,
            **crep.summary(),
        }
        report.update(truth_errors(rec, traj))
        report["seconds"] = time.perf_counter() - t_start
        return traj, report


def finger_midpoint(closed: Fit, F: np.ndarray, thr: float) -> tuple[np.ndarray | None, dict]:
    """The finger markers' midpoint in {G}, if it is a rigid point of the gripper.

    With coupled (symmetric) fingers the midpoint of F1 and F2 does not move in {G} while the
    fingers open and close; it sits next to the grasp centre, far from the body markers, so adding it
    to the fit (weight 2: a mean of two markers) removes most of the lever-arm error of the {G}
    origin. It is estimated from the closed-form fit (median over the trial) and used only if it
    does not follow the finger opening (fitted slope x range of |F1-F2| < thr/4) and its spread is
    small (robust sigma < thr/2): independent fingers leave it out.
    """
    Mw = F.mean(1)
    ok = closed.ok & np.isfinite(Mw).all(-1)
    info: dict = {"used": False}
    if ok.sum() < 30:
        info["why_not"] = "too few frames with both finger markers"
        return None, info
    M_G = transform_points(se3_inv(closed.T[ok]), Mw[ok])
    med = np.median(M_G, 0)
    # frames whose midpoint is far from the median (a ghost or glitch on a finger marker) would
    # dominate the slope fit below (or overflow it): left out of the estimate
    with np.errstate(over="ignore", invalid="ignore"):
        near = np.linalg.norm(M_G - med, axis=-1) < 25 * thr
        d = np.linalg.norm(F[ok, 0] - F[ok, 1], axis=-1)
    near &= np.isfinite(d)
    if near.sum() < 30:
        info["why_not"] = "too few frames with both finger markers"
        return None, info
    M_G, d = M_G[near], d[near]
    sig = 1.4826 * np.median(np.abs(M_G - med), 0)
    A = np.stack([np.ones_like(d), d - d.mean()], 1)
    coef, *_ = np.linalg.lstsq(A, M_G, rcond=None)
    follow = float(np.max(np.abs(coef[1])) * (np.percentile(d, 95) - np.percentile(d, 5)))
    info.update(
        {
            "m_G_mm": (med * 1e3).round(3).tolist(),
            "sigma_mm": (sig * 1e3).round(3).tolist(),
            "follows_opening_mm": round(follow * 1e3, 3),
        }
    )
    if follow > thr / 4 or np.max(sig) > thr / 2:
        info["why_not"] = "midpoint moves in {G} (fingers not symmetric?)"
        return None, info
    info["used"] = True
    return med, info


def _nanmedian(x) -> float:
    x = np.asarray(x, float)
    return float(np.nanmedian(x)) if np.isfinite(x).any() else float("nan")


def _nanpct(x, q) -> float:
    x = np.asarray(x, float)
    return float(np.nanpercentile(x, q)) if np.isfinite(x).any() else float("nan")


def fit_receptacle(X, Y, w, thr: float, name: str, names) -> tuple[np.ndarray, dict]:
    """{R} in {W} from the receptacle's markers, assumed static: median position of each marker,
    then a robust (swap/outlier-aware) closed-form fit. Reports how much it moved during the trial."""
    seen = np.isfinite(Y).all(-1)
    with np.errstate(all="ignore"):
        med = np.nanmedian(np.where(seen[..., None], Y, np.nan), axis=0)  # (M, 3)
    Ym, rep, f = clean_markers(X, med[None], w, thr, True, names)
    if not f.ok[0]:
        raise InputError(
            f"{name}: receptacle pose not recoverable from markers {', '.join(names)} "
            f"(need >= 3 consistent non-collinear markers; residuals {np.round(f.residual[0] * 1e3, 2).tolist()} mm)"
        )
    T = f.T[0]
    # how static was it: each (kept) marker's distance from its median position
    keep = np.isfinite(Ym[0]).all(-1)
    dev = np.linalg.norm(Y[:, keep] - med[keep], axis=-1)
    dev = dev[np.isfinite(dev)]
    info = {
        "residual_rms_mm": float(f.residual_rms[0] * 1e3),
        "markers_rejected": int(rep.rejected.sum()),
        "marker_motion_mm_p95": float(np.percentile(dev, 95) * 1e3) if dev.size else float("nan"),
    }
    return T, info


def truth_errors(rec: MarkerRecording, traj: PoseTrajectory) -> dict:
    """Errors against ground truth (synthetic recordings), over valid frames."""
    tr = rec.truth or {}
    if "T_R_G" not in tr and not ("T_W_G" in tr and "T_W_R" in tr):
        return {}
    T_true = np.asarray(tr["T_R_G"]) if "T_R_G" in tr else se3_inv(np.asarray(tr["T_W_R"])) @ np.asarray(tr["T_W_G"])
    t_true = np.asarray(tr.get("t", traj.t), float)
    if T_true.shape[0] != traj.t.size or not np.allclose(t_true, traj.t, atol=1e-9):
        T_true = interp_se3(traj.t, t_true, T_true)
    v = traj.valid
    if not v.any():
        return {"pos_err_mm_rms": float("nan"), "rot_err_deg_rms": float("nan")}
    dp = np.linalg.norm(traj.p_R_G[v] - T_true[v, :3, 3], axis=-1)
    dr = so3_distance(traj.R_R_G[v], T_true[v, :3, :3])
    out = {
        "pos_err_mm_rms": float(np.sqrt(np.mean(dp**2)) * 1e3),
        "pos_err_mm_max": float(dp.max() * 1e3),
        "rot_err_deg_rms": float(np.degrees(np.sqrt(np.mean(dr**2)))),
        "rot_err_deg_max": float(np.degrees(dr.max())),
        "frames_evaluated": int(v.sum()),
    }
    if "d_G" in tr:
        d_true = np.asarray(tr["d_G"], float)
        if d_true.size == traj.t.size:
            out["d_err_mm_rms"] = float(np.sqrt(np.mean((traj.d_G[v] - d_true[v]) ** 2)) * 1e3)
    return out


@register("filter", "kabsch", params=FilterParams)
class KabschFilter(PoseFilter):
    """Closed-form weighted SVD fit per frame (the baseline)."""

    def fit(self, t, X, Y, w, closed=None):
        return closed if closed is not None else kabsch(X, Y, w)


@register("filter", "se3_dls", params=Se3DlsParams)
class Se3DlsFilter(PoseFilter):
    """Damped least squares on SE(3), warm-started from the previous frame, then SE(3) smoothing."""

    params: Se3DlsParams

    def fit(self, t, X, Y, w, closed=None):
        p = self.params
        closed = closed if closed is not None else kabsch(X, Y, w)
        N = closed.ok.size
        idx = np.arange(N)
        last = np.maximum.accumulate(np.where(closed.ok, idx, -1))  # last frame with a closed form
        prev = np.concatenate([[-1], last[:-1]])  # ... strictly before this one
        near = (prev >= 0) & (t - t[np.maximum(prev, 0)] <= 0.1)  # after a long gap: own closed form
        start = np.where(near, prev, idx)
        T0 = closed.T[start]
        return gauss_newton(
            X,
            Y,
            T0,
            w,
            iterations=p.iterations,
            damping=p.damping,
            huber=None if p.huber_mm is None else p.huber_mm * 1e-3,
        )

    def smooth(self, t, T, segments):
        s = self.params.smoothing
        return T if s is None else smooth_poses(t, T, segments, s.cutoff_hz, s.order)

    def smooth_scalar(self, t, x, segments):
        s = self.params.smoothing
        return x if s is None else smooth_scalar(t, x, segments, s.cutoff_hz, s.order)
