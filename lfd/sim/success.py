"""The replay's success test: the box seated in the receptacle at the end of a trial."""
from __future__ import annotations

import numpy as np

from lfd.sim.config import SuccessCriteria


def seated_poses(p_RB: np.ndarray, R_RB: np.ndarray, crit: SuccessCriteria) -> np.ndarray:
    """The pose part of the test on box poses in {R}: positions (..., 3), rotations (..., 3, 3) -> (...,) bool
    (bottom-face centre within the position and height tolerances, tilt within its tolerance)."""
    p_RB, R_RB = np.asarray(p_RB, float), np.asarray(R_RB, float)
    tilt = np.degrees(np.arccos(np.clip(R_RB[..., 2, 2], -1.0, 1.0)))
    ok_xy = np.maximum(np.abs(p_RB[..., 0]), np.abs(p_RB[..., 1])) * 1e3 <= crit.pos_tol_mm
    ok_z = np.abs(p_RB[..., 2]) * 1e3 <= crit.height_tol_mm
    return ok_xy & ok_z & (tilt <= crit.tilt_tol_deg)


def seated_checks(p_RB: np.ndarray, R_RB: np.ndarray, touching: bool, crit: SuccessCriteria) -> dict:
    """The success test on the final box pose in {R} (see SuccessCriteria)."""
    tilt = float(np.degrees(np.arccos(np.clip(R_RB[2, 2], -1.0, 1.0))))
    released = not touching
    success = bool(seated_poses(p_RB, R_RB, crit)) and (released or not crit.require_released)
    return {"success": bool(success), "xy_mm": [float(p_RB[0] * 1e3), float(p_RB[1] * 1e3)],
            "z_mm": float(p_RB[2] * 1e3), "tilt_deg": tilt, "released": bool(released)}
