"""The solver's batched result."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


@dataclass
class SolveResult:
    """Batched solution, numpy float64; B candidates x T reference samples."""

    t: np.ndarray  # (T,)
    q: np.ndarray  # (B, T, n)
    qd: np.ndarray  # (B, T, n)
    err_pos: np.ndarray  # (B, T) m, |p_G - p_E| at the sample time
    err_rot: np.ndarray  # (B, T) rad, |log(R_E^T R_G)|
    manipulability: np.ndarray  # (B, T) sqrt(det(J J^T))
    cost: np.ndarray  # (B, T) h(q)
    limit_hit: np.ndarray  # (B,) bool: a position limit clamped during tracking
    vel_saturated: np.ndarray  # (B,) fraction of tracking substeps with the velocity scaled down
    q0: np.ndarray  # (B, n) posture after the convergence phase
    converge_err_pos: np.ndarray  # (B,) m at the end of the convergence phase
    converge_err_rot: np.ndarray  # (B,) rad
    robot_steps: int = 0  # candidate-substeps computed (convergence + tracking)
    solve_s: float = 0.0  # wall time of the loops (excludes compilation when warmed up)
    stats: dict = field(default_factory=dict)

    def error_max(self, transient_s: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
        """Per candidate max position (m) and rotation (rad) error after ``transient_s``."""
        keep = self.t - self.t[0] >= transient_s
        return self.err_pos[:, keep].max(1), self.err_rot[:, keep].max(1)
