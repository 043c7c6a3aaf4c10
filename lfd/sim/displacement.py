"""Per-trial displacements of the box's start pose (section ``replay.displacement``)."""
from __future__ import annotations

import numpy as np

from lfd.sim.config import Displacement


def sample_displacements(cfg: Displacement, n: int, rng: np.random.Generator) -> np.ndarray:
    """(n, 3) [dx m, dy m, dyaw rad]."""
    if cfg.seed is not None:
        rng = np.random.default_rng(cfg.seed)
    scale = np.array([cfg.pos_mm * 1e-3, cfg.pos_mm * 1e-3, np.deg2rad(cfg.yaw_deg)]) * cfg.scale
    if cfg.distribution == "normal":
        return rng.normal(0.0, 1.0, (n, 3)) * scale
    return rng.uniform(-1.0, 1.0, (n, 3)) * scale
