"""Per-trial displacements of the box's start pose (section ``replay.displacement``)."""
from __future__ import annotations

import numpy as np

from lfd.sim.config import Displacement

# the blocks of the deterministic sweep: which of [dx, dy, dyaw] each one moves
SWEEP_BLOCKS: tuple[tuple[str, tuple[float, float, float]], ...] = (
    ("x", (1.0, 0.0, 0.0)), ("y", (0.0, 1.0, 0.0)), ("yaw", (0.0, 0.0, 1.0)), ("xyz", (1.0, 1.0, 1.0)))


def sweep_axes(cfg: Displacement, n: int) -> list[str]:
    """The axis block of each of n sweep trials ("x", "y", "yaw", "xyz"), in trial order."""
    return [SWEEP_BLOCKS[(i // cfg.levels) % len(SWEEP_BLOCKS)][0] for i in range(n)]


def sample_displacements(cfg: Displacement, n: int, rng: np.random.Generator) -> np.ndarray:
    """(n, 3) [dx m, dy m, dyaw rad]."""
    scale = np.array([cfg.pos_mm * 1e-3, cfg.pos_mm * 1e-3, np.deg2rad(cfg.yaw_deg)]) * cfg.scale
    if cfg.distribution == "sweep":  # no randomness: the same trials in every run
        frac = np.linspace(-1.0, 1.0, cfg.levels)
        out = np.empty((n, 3))
        for i in range(n):
            mask = np.array(SWEEP_BLOCKS[(i // cfg.levels) % len(SWEEP_BLOCKS)][1])
            out[i] = frac[i % cfg.levels] * mask * scale
        return out
    if cfg.seed is not None:
        rng = np.random.default_rng(cfg.seed)
    if cfg.distribution == "normal":
        return rng.normal(0.0, 1.0, (n, 3)) * scale
    return rng.uniform(-1.0, 1.0, (n, 3)) * scale
