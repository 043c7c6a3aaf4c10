"""Task-parameterised test data: trials of the pick-and-insert whose box start moves, with their frames.

Each trial's motion (``lfd.testing.stats.synthetic_trajectories``, box nominally at (-0.25, 0.10),
yaw 0 in {R}) is carried rigidly with the trial's box start {B0} until the lift, stays in {R} from
the end of the carry, and blends between the two during the carry: the structure a TP-GMM over
{B0} and {R} should find. The frames come as ``TaskFrames`` like the filter stage's.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from lfd.geometry import rot_z, se3_inv, slerp_so3
from lfd.testing.stats import synthetic_trajectories
from lfd.types import PoseTrajectory, TaskFrames

BOX_NOMINAL = (-0.25, 0.10, 0.0)  # where the base motion grasps, [x, y, yaw] in {R}
BOX_Z = -0.05  # the box's bottom face in {R}
BLEND = (0.42, 0.62)  # phases of the carry: {B0} before, {R} after


def box_frame(x: float, y: float, yaw: float) -> np.ndarray:
    T = np.eye(4)
    T[:3, :3] = rot_z(yaw)
    T[:3, 3] = [x, y, BOX_Z]
    return T


def carry(traj: PoseTrajectory, T_R_B0: np.ndarray, moved: bool = True) -> PoseTrajectory:
    """The trial with its box-bound part moved from the nominal box pose to T_R_B0."""
    M = T_R_B0 @ se3_inv(box_frame(*BOX_NOMINAL))
    s = traj.t / traj.t[-1]
    beta = np.clip((s - BLEND[0]) / (BLEND[1] - BLEND[0]), 0.0, 1.0)
    beta = 3 * beta**2 - 2 * beta**3  # smooth
    p_b = traj.p_R_G @ M[:3, :3].T + M[:3, 3]
    R_b = M[:3, :3] @ traj.R_R_G
    p = (1 - beta)[:, None] * p_b + beta[:, None] * traj.p_R_G
    R = slerp_so3(R_b, traj.R_R_G, beta)
    return dataclasses.replace(traj, p_R_G=p, R_R_G=R)


def framed_trajectories(
    n_trials: int, n_samples: int = 1000, rng: int = 0, spread: tuple[float, float] = (0.05, 30.0), **kw
) -> tuple[list[PoseTrajectory], list[TaskFrames]]:
    """``n_trials`` trials with the box start drawn uniformly within +-spread (m, deg) around the nominal one."""
    g = np.random.default_rng(rng)
    trajs, frames = [], []
    for tr in synthetic_trajectories(n_trials, n_samples, rng=rng, **kw):
        u = g.uniform(-1, 1, 3)
        B0 = box_frame(
            BOX_NOMINAL[0] + spread[0] * u[0],
            BOX_NOMINAL[1] + spread[0] * u[1],
            BOX_NOMINAL[2] + np.radians(spread[1]) * u[2],
        )
        trajs.append(carry(tr, B0))
        cov = np.diag([1e-10] * 3 + [1e-8] * 3)
        frames.append(
            TaskFrames(
                trial=tr.trial,
                names=["B0", "R"],
                T=np.stack([B0, np.eye(4)]),
                T_W=np.stack([B0, np.eye(4)]),
                cov=np.stack([cov, cov]),
                window=np.zeros((2, 2)),
                residual_rms=np.zeros(2),
            )
        )
    return trajs, frames
