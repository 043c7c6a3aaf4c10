"""The replay's success test: the box seated in the receptacle at the end of a trial."""
from __future__ import annotations

import numpy as np

from lfd.sim.config import SuccessCriteria


def seated_checks(p_RB: np.ndarray, R_RB: np.ndarray, touching: bool, crit: SuccessCriteria) -> dict:
    """The success test on the final box pose in {R} (see SuccessCriteria)."""
    tilt = float(np.degrees(np.arccos(np.clip(R_RB[2, 2], -1.0, 1.0))))
    ok_xy = bool(max(abs(p_RB[0]), abs(p_RB[1])) * 1e3 <= crit.pos_tol_mm)
    ok_z = bool(abs(p_RB[2]) * 1e3 <= crit.height_tol_mm)
    ok_tilt = tilt <= crit.tilt_tol_deg
    released = not touching
    success = ok_xy and ok_z and ok_tilt and (released or not crit.require_released)
    return {"success": bool(success), "xy_mm": [float(p_RB[0] * 1e3), float(p_RB[1] * 1e3)],
            "z_mm": float(p_RB[2] * 1e3), "tilt_deg": tilt, "released": bool(released)}
