"""The artefacts that flow between stages (the data flow is drawn in docs/concepts.md).

Plain dataclasses of numpy arrays, SI units, frames in the names (``T_R_G`` = pose of {G} in {R}).
Each can be written to and read from the artefact store unchanged (``lfd.artefacts``): array
fields go to ``.npz``, the other fields (str, int, float, bool, list, dict of those) to JSON.
Optional arrays may be ``None``.

Only the classes marked ``@artefact_type`` are ever rebuilt from a stored artefact: the store reads
a class name from JSON in a run folder that may come from anyone, so it looks that name up in
``ARTEFACT_TYPES`` and never imports what the file names.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

# stored type name ("module.qualname", as the store writes it) -> class
ARTEFACT_TYPES: dict[str, type] = {}


def artefact_type(cls: type) -> type:
    """Allow the artefact store to read ``cls`` back (a plugin's own artefact dataclass too)."""
    ARTEFACT_TYPES[f"{cls.__module__}.{cls.__qualname__}"] = cls
    return cls


@artefact_type
@dataclass
class MarkerRecording:
    """One trial as a capture system delivers it, in the mocap world {W}."""

    trial: str
    t: np.ndarray  # (N,) s, one clock for markers and wrench
    labels: list[str]  # M marker labels
    markers: np.ndarray  # (N, M, 3) m in {W}; NaN where a marker was not seen
    wrench_t: np.ndarray | None = None  # (K,) s, F/T sensor clock (same time base)
    wrench: np.ndarray | None = None  # (K, 6) [Fx Fy Fz Mx My Mz] on {R}, in {R}, N and N*m
    source: str = ""  # file it came from, "" for in-memory
    units_note: str = ""  # what the reader converted ("POINT:UNITS mm -> m")
    truth: dict[str, np.ndarray] = field(default_factory=dict)  # ground truth when synthetic:
    # "t", "T_W_G" (N,4,4), "T_W_R" (4,4), "T_R_G" (N,4,4), "d_G" (N,), "T_W_B" (N,4,4)


@artefact_type
@dataclass
class PoseTrajectory:
    """The filtered gripper pose of one trial, in the receptacle frame {R}."""

    trial: str
    t: np.ndarray  # (N,) s
    p_R_G: np.ndarray  # (N, 3) m
    R_R_G: np.ndarray  # (N, 3, 3)
    d_G: np.ndarray  # (N,) m, finger distance
    n_markers: np.ndarray  # (N,) int, gripper markers used
    residual_rms: np.ndarray  # (N,) m
    filled: np.ndarray  # (N,) bool, pose interpolated across a short gap
    valid: np.ndarray  # (N,) bool, False inside gaps too long to fill: excluded downstream
    T_W_R: np.ndarray  # (4, 4) receptacle pose in {W} recovered from its markers
    wrench_t: np.ndarray | None = None  # (K,) s
    wrench: np.ndarray | None = None  # (K, 6) on {R}, in {R}


@artefact_type
@dataclass
class TaskFrames:
    """The task frames of one trial, recovered from its markers (``lfd.mocap.frames``): {B0} the box at
    rest before the grasp (when the box carries markers) and {R} the receptacle."""

    trial: str
    names: list[str]  # F frame names, e.g. ["B0", "R"]
    T: np.ndarray  # (F, 4, 4) pose of each frame in {R}, the frame of the trajectories ({R} itself: identity)
    T_W: np.ndarray  # (F, 4, 4) pose in {W}
    cov: np.ndarray  # (F, 6, 6) covariance of xi = [rho m, theta rad], T_true = T exp(xi) (the frame's own axes)
    window: np.ndarray  # (F, 2) s, first and last time of the frames fitted
    residual_rms: np.ndarray  # (F,) m, marker residuals about the fitted pose


@artefact_type
@dataclass
class Reference:
    """What the robot follows: the regressed mean over time and its uncertainty, in {R}."""

    t: np.ndarray  # (T,) s
    p: np.ndarray  # (T, 3) m
    R: np.ndarray  # (T, 3, 3)
    d: np.ndarray  # (T,) m
    cov: np.ndarray  # (T, 7, 7) covariance of [p, r, d]; r in the tangent space at R(t), right perturbation R(t) exp(r)
    wrench_mean: np.ndarray | None = None  # (T, 6) demonstration wrench on {R}
    wrench_cov: np.ndarray | None = None  # (T, 6, 6)
    regressor: str = ""


@artefact_type
@dataclass
class Placement:
    """Base-placement result: scores of every candidate and the joint solution at the chosen base."""

    bases: np.ndarray  # (B, 3) candidate base poses [x, y, yaw] of {S} in {R} (z fixed: base_z)
    score: np.ndarray  # (B,) time-averaged manipulability (NaN/-inf where infeasible)
    feasible: np.ndarray  # (B,) bool
    best: np.ndarray  # (3,) chosen [x, y, yaw]
    T_R_S: np.ndarray  # (4, 4) chosen base pose in {R}
    t: np.ndarray  # (T,) s
    q: np.ndarray  # (T, 7) rad, joint solution q_hat(t) at the chosen base
    qd: np.ndarray  # (T, 7) rad/s
    d: np.ndarray  # (T,) m, finger distance to command
    manipulability: np.ndarray  # (T,) sqrt(det(J J^T)) along the solution
    err_pos: np.ndarray  # (T,) m, tracking error
    err_rot: np.ndarray  # (T,) rad


@artefact_type
@dataclass
class Calibration:
    """Recalibration of the robot: joint offsets and the base pose re-estimated in {R}."""

    dq: np.ndarray  # (7,) rad, estimated joint offsets (q_true = q_measured + dq)
    T_R_S: np.ndarray  # (4, 4) estimated base pose in {R}
    dq_true: np.ndarray | None = None  # (7,) the simulated robot's real offsets
    T_R_S_true: np.ndarray | None = None  # (4, 4)
    method: str = ""


@artefact_type
@dataclass
class Replay:
    """All replay trials, batched trial-first."""

    t: np.ndarray  # (T,) s, common time base
    q: np.ndarray  # (N, T, 7)
    tau: np.ndarray  # (N, T, 7) commanded torque after the safety filter
    wrench: np.ndarray  # (N, T, 6) on {R}, in {R}: -(reading - reading at rest)
    box_pose: np.ndarray  # (N, T, 7) [x y z qw qx qy qz] of {B} in {R}
    displacement: np.ndarray  # (N, 3) [dx m, dy m, dyaw rad] of the box's initial pose
    success: np.ndarray  # (N,) bool
    interventions: np.ndarray  # (N,) int, torque-filter interventions per trial
    penetration_mm: np.ndarray  # (N,) deepest held-fixed contact penetration, mm
    adapt_t: np.ndarray | None = None  # (M,) control clock of the online adaptation's calls (None: adaptation=none)
    adapt_tau: np.ndarray | None = None  # (N, M) where each trial's reference clock was then, s
    adapt_offset: np.ndarray | None = None  # (N, M, 6) the correction in {R} in force then: m, rad
    t_end: np.ndarray | None = None  # (N,) s, each trial's last log time: an adapted trial ends once it has run the
    # room its held clock used; past its end its rows repeat its last one (and its clock runs on at full rate)
