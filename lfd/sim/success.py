"""The replay's success test: the task's registered predicate on the held part's final pose in {R}
(``task.success`` with ``task.tolerance``; lfd.world.task)."""

from __future__ import annotations

import numpy as np


def seated_poses(p_RB: np.ndarray, R_RB: np.ndarray, task, wrench=None) -> np.ndarray:
    """The pose part of the test on part poses in {R}: positions (..., 3), rotations (..., 3, 3) -> (...,) bool."""
    return task.seated_poses(p_RB, R_RB, wrench)


def seated_checks(p_RB: np.ndarray, R_RB: np.ndarray, touching: bool, task, wrench=None) -> dict:
    """The success test on the final part pose in {R} (and "released": no gripper contact)."""
    return task.check_success(p_RB, R_RB, touching, wrench)
