"""Where the undisplaced held part starts (``replay.held_nominal``): the task's start, or a start computed from
the plan (under its grasp, or where it seats the part exactly: privileged scenarios, defined by the plan)."""

from __future__ import annotations

import numpy as np

from lfd.kinematics.robot import RobotModel
from lfd.sim.config import ReplayConfig
from lfd.sim.gripper_command import grasp_levels, grasp_state


def _fold(yaw: float, period: float) -> float:
    """yaw folded into (-period/2, period/2]: the part looks the same every ``period`` rad (task.yaw_period)."""
    return float((yaw + period / 2) % period - period / 2)


def grasp_held_start(
    t, q_hat, d, T_R_S, task, robot_cfg=None, replay_cfg: ReplayConfig | None = None
) -> np.ndarray | None:
    """[x, y, yaw] in {R} of a held part under the planned grasp: the tool pose T_R_S FK(q_hat) when d(t)
    first falls below the grasp level (:func:`grasp_levels`; None if the path never closes). yaw
    folded by the part's symmetry (``task.yaw_period``)."""
    close_below, _ = grasp_levels(task.part_width, task.gripper.open_width, replay_cfg or ReplayConfig())
    closed = np.flatnonzero(np.asarray(d) < close_below)
    if closed.size == 0:
        return None
    T = np.asarray(T_R_S, float) @ RobotModel(robot_cfg).fk(np.asarray(q_hat)[closed[:1]]).detach().numpy()[0]
    yaw = float(np.arctan2(T[1, 0], T[0, 0]))  # R_R_G = Rz(yaw) diag(1, -1, -1)
    yaw = _fold(yaw, task.yaw_period)
    return np.array([T[0, 3], T[1, 3], yaw])


def seat_held_start(
    t, q_hat, d, T_R_S, task, robot_cfg=None, replay_cfg: ReplayConfig | None = None
) -> np.ndarray | None:
    """[x, y, yaw] in {R} of a held part the planned path seats exactly: the planned grasp pose times the
    inverse of the planned release pose (the last closed sample), the part's frame at {R} when seated.

    The demonstrator does not grasp the part centred: the reference's release pose carries the
    demonstrations' mean in-hand offset (their parts sat in the fixed part, the hand around them
    off centre). A part centred under the planned grasp (:func:`grasp_held_start`) is seated off by
    that offset; this start is where the demonstrations' parts were, as the reference implies it.
    The grasp and the release: the first and last closed samples of the grasp levels
    (:func:`grasp_levels`). None if the path never closes."""
    levels = grasp_levels(task.part_width, task.gripper.open_width, replay_cfg or ReplayConfig())
    closed = np.flatnonzero(grasp_state(np.clip(np.asarray(d, float), 0.0, task.gripper.open_width), *levels))
    if closed.size == 0:
        return None
    T_g, T_r = np.asarray(T_R_S, float) @ RobotModel(robot_cfg).fk(np.asarray(q_hat)[closed[[0, -1]]]).detach().numpy()
    T = T_g @ np.linalg.inv(T_r)
    yaw = float(np.arctan2(T[1, 0], T[0, 0]))
    yaw = _fold(yaw, task.yaw_period)
    return np.array([T[0, 3], T[1, 3], yaw])


def nominal_held_start(replay, t, q_hat, d, T_R_S, task, robot_cfg=None) -> np.ndarray | None:
    """The undisplaced held part's start of ``replay.held_nominal`` ('seat', 'grasp'; None = 'task': part_start)."""
    if replay.held_nominal == "seat":
        return seat_held_start(t, q_hat, d, T_R_S, task, robot_cfg, replay)
    if replay.held_nominal == "grasp":
        return grasp_held_start(t, q_hat, d, T_R_S, task, robot_cfg, replay)
    return None
