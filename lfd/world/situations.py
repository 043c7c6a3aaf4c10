"""Per-trial task situations: where the held part starts and where the fixed part stands.

A :class:`Situation` moves the held part's start around ``task.part_start`` (in the nominal {R}) and the
fixed part around ``task.p_W_R`` / ``yaw_W_R`` (in {W}, about its own origin). The demonstrations
draw one per trial from ``task.held_spread`` / ``task.fixed_spread`` (uniform within the
half-widths) on a random stream of their own, so that a run without spreads draws nothing and
stays bit-identical.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from lfd.geometry import rot_z


@dataclass(frozen=True)
class Situation:
    held: tuple[float, float, float] = (0.0, 0.0, 0.0)  # [dx m, dy m, dyaw rad] of the held part's start, nominal {R}
    fixed: tuple[float, float, float] = (0.0, 0.0, 0.0)  # [dx m, dy m, dyaw rad] of {R} (the fixed part) in {W}

    def T_W_R(self, T_W_R_nominal: np.ndarray) -> np.ndarray:
        """The fixed part's pose {R} in {W}: shifted in {W}, turned about its own (vertical) axis."""
        T = np.array(T_W_R_nominal, float, copy=True)
        T[:2, 3] += self.fixed[:2]
        T[:3, :3] = rot_z(self.fixed[2]) @ T[:3, :3]
        return T


def draw_situation(held_spread, fixed_spread, rng: np.random.Generator) -> Situation | None:
    """Uniform draws within +-[m, m, deg] of each spread; None when both are zero (nothing drawn)."""
    (bm, bdeg), (rm, rdeg) = held_spread, fixed_spread
    if not (bm or bdeg or rm or rdeg):
        return None
    u = rng.uniform(-1.0, 1.0, size=6)
    return Situation(
        held=(bm * u[0], bm * u[1], float(np.radians(bdeg) * u[2])),
        fixed=(rm * u[3], rm * u[4], float(np.radians(rdeg) * u[5])),
    )


def situation_rng(seed: int, trial: int) -> np.random.Generator:
    """The situations' own stream for trial ``trial`` (the trial's main stream is default_rng([seed, i]))."""
    return np.random.default_rng([int(seed), int(trial), 7919])
