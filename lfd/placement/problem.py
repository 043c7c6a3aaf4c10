"""Scoring candidate base poses: one batched PMP solve per round of candidates.

A candidate is [x, y, yaw] of the robot base {S} in {R}, at the fixed height ``base_z`` (the base
stands on the table). Its score is the time average along the solution of the manipulability
measure ``score_measure``: ``sqrt_det`` = sqrt(det(J J^T)) (Yoshikawa's w, the default) or ``det`` =
det(J J^T) (the paper's); it is infeasible (score NaN) when
- ``keep_out``: the base centre is closer than ``keep_out_radius`` (horizontally) to the task:
  the fixed part, the held part's start or any reference sample's (x, y) (the carried part's path);
- ``tracking``: the tracking error after the solver's transient exceeds err_pos_max / err_rot_max
  (this also catches unreachable bases);
- ``limits``: a joint position limit was hit (clamped) while tracking.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from lfd.errors import ConfigError

REASONS = ("ok", "keep_out", "tracking", "limits")
SCORE_MEASURES = ("sqrt_det", "det")


def base_matrix(bases: np.ndarray, z: float) -> np.ndarray:
    """[x, y, yaw] (N, 3) -> T_R_S (N, 4, 4) at height z."""
    b = np.atleast_2d(np.asarray(bases, float))
    c, s = np.cos(b[:, 2]), np.sin(b[:, 2])
    T = np.zeros((len(b), 4, 4))
    T[:, 0, 0], T[:, 0, 1], T[:, 1, 0], T[:, 1, 1] = c, -s, s, c
    T[:, 2, 2] = T[:, 3, 3] = 1.0
    T[:, 0, 3], T[:, 1, 3], T[:, 2, 3] = b[:, 0], b[:, 1], z
    return T


@dataclass
class Evaluation:
    """Result of one batch of candidates."""

    bases: np.ndarray  # (N, 3)
    score: np.ndarray  # (N,) time-averaged score measure, NaN where infeasible
    raw_score: np.ndarray  # (N,) time-averaged score measure regardless of feasibility
    feasible: np.ndarray  # (N,) bool
    reason: list[str]  # (N,) one of REASONS
    err_pos_max: np.ndarray  # (N,) m after the transient
    err_rot_max: np.ndarray  # (N,) rad
    solve: object = None  # SolveResult of the batch (q, qd, errors, manipulability over time)
    seconds: float = 0.0


@dataclass
class PlacementProblem:
    robot: object
    cost: object
    solver: object  # PMPSolver
    reference: object  # lfd.types.Reference in {R}
    base_z: float
    keep_out_xy: np.ndarray  # (M, 2) task points in {R} to keep the base away from
    keep_out_radius: float
    err_pos_max: float  # m
    err_rot_max: float  # rad
    transient_s: float
    score_measure: str = "sqrt_det"  # one of SCORE_MEASURES
    n_evaluated: int = 0
    robot_steps: int = 0
    solve_s: float = 0.0
    history: list = field(default_factory=list)

    def keep_out(self, bases: np.ndarray) -> np.ndarray:
        if len(self.keep_out_xy) == 0 or self.keep_out_radius <= 0:
            return np.zeros(len(bases), bool)
        d = np.linalg.norm(bases[:, None, :2] - self.keep_out_xy[None], axis=-1).min(1)
        return d < self.keep_out_radius

    def evaluate(self, bases: np.ndarray, k_h_scale: np.ndarray | None = None, keep: bool = True) -> Evaluation:
        """Solve every candidate in one batch (B >= 2: a single candidate is padded)."""
        bases = np.atleast_2d(np.asarray(bases, float))
        n = len(bases)
        pad = n == 1  # torch.compile(dynamic=True) specialises B = 1: keep batches >= 2
        bb = np.concatenate([bases, bases]) if pad else bases
        kh = None if k_h_scale is None else np.asarray(k_h_scale, float)
        if pad and kh is not None:
            kh = np.concatenate([kh, kh])
        t0 = time.perf_counter()
        sol = self.solver.solve(self.robot, self.cost, base_matrix(bb, self.base_z), self.reference, k_h_scale=kh)
        seconds = time.perf_counter() - t0
        if pad:
            sol = _take(sol, slice(0, 1))
        e_p, e_r = sol.error_max(self.transient_s)
        w = sol.manipulability  # sqrt(det(J J^T)) per sample
        if self.score_measure not in SCORE_MEASURES:
            raise ConfigError(f"config error: score measure {self.score_measure!r}: expected one of {SCORE_MEASURES}")
        raw = (w * w if self.score_measure == "det" else w).mean(1)
        ko = self.keep_out(bases)
        bad_track = ~((e_p <= self.err_pos_max) & (e_r <= self.err_rot_max) & np.isfinite(raw))
        reason = np.where(ko, "keep_out", np.where(bad_track, "tracking", np.where(sol.limit_hit, "limits", "ok")))
        feasible = reason == "ok"
        ev = Evaluation(
            bases=bases,
            score=np.where(feasible, raw, np.nan),
            raw_score=raw,
            feasible=feasible,
            reason=reason.tolist(),
            err_pos_max=e_p,
            err_rot_max=e_r,
            solve=sol,
            seconds=seconds,
        )
        self.n_evaluated += n
        self.robot_steps += sol.robot_steps
        self.solve_s += sol.solve_s
        if keep:
            self.history.append(ev)
        return ev


def _take(sol, idx):
    """A SolveResult restricted to candidates ``idx``."""
    from dataclasses import replace

    kw = {}
    for name in (
        "q",
        "qd",
        "err_pos",
        "err_rot",
        "manipulability",
        "cost",
        "limit_hit",
        "vel_saturated",
        "q0",
        "converge_err_pos",
        "converge_err_rot",
    ):
        kw[name] = getattr(sol, name)[idx]
    return replace(sol, **kw)
