"""The statistics' dataset: every trial's valid samples as xi = [t, p(3), r(3), d] in {R}.

* t: s from the trial's first sample, after the optional time alignment (``lfd.stats.align``).
* p = p_R_G (m); d = d_G (m).
* r = log(R_ref^T R_R_G) (rad): the rotation as a vector in the tangent space at a reference
  rotation R_ref (the Karcher mean of all valid samples by default), so R = R_ref exp(r). Near
  R_ref this chart is far from its singularity at |r| = pi, which is why a gripper pointing straight
  down (180 deg from {R}) is harmless here, unlike log(R) itself. r is unwrapped along time
  (:func:`unwrap_rotvec`), so a trial that does rotate beyond pi from R_ref stays continuous.
* Samples with ``valid == False`` are dropped.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from lfd.errors import InputError
from lfd.geometry import karcher_mean_so3, so3_log
from lfd.stats.align import align_times
from lfd.types import PoseTrajectory

FEATURES = ("t", "px", "py", "pz", "rx", "ry", "rz", "d")  # the columns of xi
OUTPUTS = FEATURES[1:]
REFERENCE_ROTATIONS = ("karcher", "first", "identity")


def unwrap_rotvec(r: np.ndarray) -> np.ndarray:
    """Make a sequence of rotation vectors (N, 3) continuous in time (no jump of ~2 pi).

    log() returns angles in [0, pi]; crossing pi flips the axis. Like ``np.unwrap`` for angles:
    the axis is made sign-continuous (cumulative product of the signs of consecutive dot products),
    the signed angle along it is unwrapped with period 2 pi, and r = angle * axis. Vectorised.
    The first sample keeps its principal value (|r| <= pi).
    """
    r = np.asarray(r, dtype=np.float64)
    if len(r) < 2:
        return r.copy()
    theta = np.linalg.norm(r, axis=1)
    axis = np.where(theta[:, None] > 1e-12, r / np.maximum(theta, 1e-300)[:, None], 0.0)
    dots = np.sum(axis[1:] * axis[:-1], axis=1)
    flip = np.concatenate([[1.0], np.where(dots < 0, -1.0, 1.0)])
    sgn = np.cumprod(flip)
    phi = np.unwrap(sgn * theta, period=2 * np.pi)
    return (phi * sgn)[:, None] * axis


@dataclass
class Demos:
    """All trials after exclusion, alignment and the rotation chart; per-trial lists, SI units."""

    trials: list[str]
    t: list[np.ndarray]  # (N_i,) s on the common clock, valid samples only
    y: list[np.ndarray]  # (N_i, 7) [p m, r rad, d m]
    R_ref: np.ndarray  # (3, 3) chart centre: R = R_ref exp(r)
    wrench_t: list[np.ndarray | None]  # (K_i,) s on the common clock (None: trial has no wrench)
    wrench: list[np.ndarray | None]  # (K_i, 6) on {R}, in {R}
    t_gaps: list[np.ndarray]  # (G_i, 2) [start, end] on the common clock of invalid stretches
    t_end: list[float] | None = None  # each trial's last sample on the common clock, seen or not

    @property
    def duration(self) -> float:
        """The demonstrations' common duration: every trial was recording on [0, duration] (an
        occlusion at a trial's end does not shorten it: lfd.stats.coverage counts who observed)."""
        return float(min(self.t_end if self.t_end is not None else [t[-1] for t in self.t]))

    @property
    def xi(self) -> np.ndarray:
        """(N, 8) all samples [t, p, r, d] stacked."""
        return np.concatenate([np.concatenate([t[:, None], y], axis=1) for t, y in zip(self.t, self.y)])

    def query_times(self, rate_hz: float) -> np.ndarray:
        """Uniform times at ``rate_hz`` over [0, duration]."""
        n = int(np.floor(self.duration * rate_hz + 1e-9)) + 1
        return np.arange(n) / rate_hz

    def resample(self, tq: np.ndarray) -> np.ndarray:
        """(n_trials, T, 7) each trial linearly interpolated at tq; NaN outside its time span and
        inside its invalid stretches (r interpolated in the chart, i.e. along the unwrapped vector)."""
        out = np.full((len(self.t), len(tq), 7), np.nan)
        for i, (t, y, gaps) in enumerate(zip(self.t, self.y, self.t_gaps)):
            inside = (tq >= t[0]) & (tq <= t[-1])
            for g0, g1 in gaps:
                inside &= ~((tq > g0) & (tq < g1))
            tt = tq[inside]
            out[i, inside] = np.stack([np.interp(tt, t, y[:, k]) for k in range(7)], axis=1)
        return out


def _check(traj: PoseTrajectory, i: int) -> None:
    name = f"filter.trajectories[{i}] ({traj.trial})"
    N = len(np.asarray(traj.t))
    shapes = {"p_R_G": (N, 3), "R_R_G": (N, 3, 3), "d_G": (N,), "valid": (N,)}
    for f, shp in shapes.items():
        got = np.shape(getattr(traj, f))
        if got != shp:
            raise InputError(f"{name}.{f}: shape {got}; expected {shp} for {N} samples")
    if N >= 2 and np.any(np.diff(traj.t) <= 0):
        raise InputError(f"{name}.t: not strictly increasing; expected increasing sample times")
    v = np.asarray(traj.valid, bool)
    if v.sum() < 2:
        raise InputError(f"{name}.valid: {int(v.sum())} valid samples; expected at least 2")
    for f in ("p_R_G", "R_R_G", "d_G"):
        if not np.all(np.isfinite(np.asarray(getattr(traj, f))[v])):
            raise InputError(f"{name}.{f}: NaN/inf in valid samples; expected finite values where valid")
    if (traj.wrench is None) != (traj.wrench_t is None):
        raise InputError(f"{name}.wrench: wrench and wrench_t must both be set or both be None")
    if traj.wrench is not None and np.shape(traj.wrench) != (len(traj.wrench_t), 6):
        raise InputError(f"{name}.wrench: shape {np.shape(traj.wrench)}; expected ({len(traj.wrench_t)}, 6)")


def _gaps(t: np.ndarray, valid: np.ndarray) -> np.ndarray:
    """[start, end] times (valid samples bounding each invalid run) on the trial's own clock."""
    bad = ~valid
    if not bad.any():
        return np.zeros((0, 2))
    edges = np.diff(np.concatenate([[0], bad.astype(int), [0]]))
    starts, ends = np.flatnonzero(edges == 1), np.flatnonzero(edges == -1) - 1  # inclusive runs
    t0 = t[np.maximum(starts - 1, 0)]
    t1 = t[np.minimum(ends + 1, len(t) - 1)]
    return np.stack([t0, t1], axis=1)


def reference_rotation(Rs: list[np.ndarray], how: str = "karcher") -> np.ndarray:
    if how == "karcher":
        return karcher_mean_so3(np.concatenate(Rs))
    if how == "first":
        return Rs[0][0].copy()
    if how == "identity":
        return np.eye(3)
    raise ValueError(f"reference_rotation={how!r}; expected one of {', '.join(REFERENCE_ROTATIONS)}")


def build_demos(
    trajectories: list[PoseTrajectory],
    reference: str = "karcher",
    align: str = "none",
    dtw_max_points: int = 400,
    dtw_band: float | None = 0.25,
) -> Demos:
    """Trials -> :class:`Demos` (valid samples, common clock, rotations in the R_ref chart)."""
    if not trajectories:
        raise InputError("filter.trajectories: empty list; expected at least one PoseTrajectory")
    for i, tr in enumerate(trajectories):
        _check(tr, i)
    valid = [np.asarray(tr.valid, bool) for tr in trajectories]
    t0 = [float(np.asarray(tr.t)[0]) for tr in trajectories]
    ts = [np.asarray(tr.t, np.float64)[v] - s for tr, v, s in zip(trajectories, valid, t0)]
    Rs = [np.asarray(tr.R_R_G, np.float64)[v] for tr, v in zip(trajectories, valid)]
    R_ref = reference_rotation(Rs, reference)
    ys = []
    for tr, v, R in zip(trajectories, valid, Rs):
        r = unwrap_rotvec(so3_log(R_ref.T @ R))
        ys.append(
            np.concatenate([np.asarray(tr.p_R_G, np.float64)[v], r, np.asarray(tr.d_G, np.float64)[v, None]], axis=1)
        )
    new_t = align_times(ts, ys, align, dtw_max_points, dtw_band)
    gaps, wts, wrs = [], [], []
    for tr, v, s, t_old, t_new in zip(trajectories, valid, t0, ts, new_t):
        g = _gaps(np.asarray(tr.t, np.float64) - s, v)
        gaps.append(np.interp(g, t_old, t_new) if len(g) else g)
        if tr.wrench is None:
            wts.append(None)
            wrs.append(None)
        else:
            wt = np.asarray(tr.wrench_t, np.float64) - s
            keep = (wt >= t_old[0]) & (wt <= t_old[-1]) & np.all(np.isfinite(tr.wrench), axis=1)
            wts.append(np.interp(wt[keep], t_old, t_new))
            wrs.append(np.asarray(tr.wrench, np.float64)[keep])
    t_end = [float(tn[-1] + (float(tr.t[-1]) - s - to[-1])) for tr, s, to, tn in zip(trajectories, t0, ts, new_t)]
    return Demos([tr.trial for tr in trajectories], new_t, ys, R_ref, wts, wrs, gaps, t_end)
