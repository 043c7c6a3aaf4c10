"""Warnings about the demonstrations that do not stop a run but change what it means.

* two trials whose mean gripper orientations differ by more than ``MAX_ORIENTATION_DEG``: a
  mislabelled marker set or a different grasp, and the mean of the two is neither;
* a gripper that never closes on the held part (finger distance never below its width plus
  ``GRASP_TOL_M``, the replay's default grasp tolerance): nothing was carried;
* a trial longer or shorter than ``DURATION_RATIO`` times the median: an aborted or a paused take.

Each is one line; the regressor stage puts them in its summary's ``warnings`` and on stderr.
"""

from __future__ import annotations

import sys

import numpy as np

from lfd.geometry import karcher_mean_so3, so3_distance

MAX_ORIENTATION_DEG = 90.0
GRASP_TOL_M = 0.004
DURATION_RATIO = 1.5


def orientation_warnings(trials: list[str], rotations: list[np.ndarray]) -> list[str]:
    means = [karcher_mean_so3(R) for R in rotations]
    out = []
    for i in range(len(means)):
        for j in range(i + 1, len(means)):
            deg = float(np.rad2deg(so3_distance(means[i], means[j])))
            if deg > MAX_ORIENTATION_DEG:
                out.append(
                    f"trials {trials[i]} and {trials[j]} hold the gripper {deg:.0f} deg apart (mean orientations); "
                    f"expected within {MAX_ORIENTATION_DEG:.0f} deg: a mislabelled marker or another grasp?"
                )
    return out


def grasp_warnings(trials: list[str], finger: list[np.ndarray], part_width: float) -> list[str]:
    limit = part_width + GRASP_TOL_M
    return [
        f"trial {name}: the gripper never closes (finger distance >= {1e3 * float(np.min(d)):.1f} mm, "
        f"grasping is below {1e3 * limit:.1f} mm = task.part_width + {1e3 * GRASP_TOL_M:.0f} mm)"
        for name, d in zip(trials, finger)
        if len(d) and float(np.min(d)) >= limit
    ]


def duration_warnings(trials: list[str], durations: list[float]) -> list[str]:
    med = float(np.median(durations))
    if len(durations) < 2 or med <= 0:
        return []
    return [
        f"trial {name} lasts {d:.1f} s, {d / med:.2f}x the median {med:.1f} s (expected within "
        f"{DURATION_RATIO:g}x): an aborted or a paused take?"
        for name, d in zip(trials, durations)
        if not med / DURATION_RATIO <= d <= med * DURATION_RATIO
    ]


def demo_warnings(trajectories, part_width: float) -> list[str]:
    """All the warnings for these PoseTrajectory trials (valid samples only)."""
    names = [tr.trial for tr in trajectories]
    valid = [np.asarray(tr.valid, bool) for tr in trajectories]
    rots = [np.asarray(tr.R_R_G, float)[v] for tr, v in zip(trajectories, valid)]
    fingers = [np.asarray(tr.d_G, float)[v] for tr, v in zip(trajectories, valid)]
    durations = [float(np.asarray(tr.t)[-1] - np.asarray(tr.t)[0]) for tr in trajectories]
    return (
        orientation_warnings(names, rots)
        + grasp_warnings(names, fingers, part_width)
        + duration_warnings(names, durations)
    )


def report_warnings(stage: str, warnings: list[str]) -> list[str]:
    """Print each warning to stderr as ``lfd: warning: <stage>: ...``; returns them for the summary."""
    for w in warnings:
        print(f"lfd: warning: {stage}: {w}", file=sys.stderr, flush=True)
    return warnings
