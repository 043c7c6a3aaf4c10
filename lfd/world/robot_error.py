"""Section ``robot_error``: the simulated robot's true, unknown errors (what calibration estimates).

The simulated robot differs from the nominal model by joint offsets dq_true (encoders read
q_true - dq_true) and a base placement error (T_R_S_true = exp(xi) T_R_S_nominal). Both are drawn
once with their own seed, so ``calibration=none`` and ``calibration=joint_offsets`` face the same
robot in a multirun, and changing the replay's trials does not change the robot.
"""
from __future__ import annotations

import numpy as np
from pydantic import Field

from lfd.config import register_section
from lfd.geometry import se3_exp
from lfd.registry import Params


class RobotError(Params):
    """The simulated robot's unknown errors, drawn once with their own seed (same robot in every run)."""

    joint_offset_sigma_deg: float = Field(0.5, ge=0, description="encoder offsets, 1 sigma per joint")
    base_pos_sigma_mm: float = Field(2.0, ge=0, description="base placement error, 1 sigma per axis")
    base_rot_sigma_deg: float = Field(0.2, ge=0, description="base orientation error, 1 sigma per axis")
    seed: int = Field(7, ge=0)


register_section("robot_error", RobotError)


def robot_truth(err: RobotError, T_R_S_nominal: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(dq_true (7,), T_R_S_true) of the simulated robot drawn from ``err``."""
    rng = np.random.default_rng(err.seed)
    dq = rng.normal(0.0, np.deg2rad(err.joint_offset_sigma_deg), 7)
    xi = np.concatenate([rng.normal(0.0, err.base_pos_sigma_mm * 1e-3, 3),
                         rng.normal(0.0, np.deg2rad(err.base_rot_sigma_deg), 3)])
    return dq, se3_exp(xi) @ np.asarray(T_R_S_nominal, float)
