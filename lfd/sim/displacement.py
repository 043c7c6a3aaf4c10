"""Per-trial displacements of the held part's start pose (section ``replay.displacement``)."""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from lfd.errors import ConfigError
from lfd.sim.config import Displacement


class DemoSpread(NamedTuple):
    """How the demonstrations' held-part starts spread around task.part_start: normal sigmas plus a uniform
    half-width."""

    sigma_m: float  # x and y, 1 sigma
    sigma_deg: float  # yaw, 1 sigma
    spread_m: float = 0.0  # x and y, uniform +-
    spread_deg: float = 0.0  # yaw, uniform +-


def demonstrated_spread(demos, task) -> DemoSpread:
    """The spread of the synthetic demonstrations' held-part starts (``task.held_sigma``, ``held_spread``;
    lfd.synth.simulate draws them so). ConfigError for a source that does not say how it spread them."""
    if demos.name != "synthetic":
        raise ConfigError(
            f"config error: replay.displacement.distribution=demonstrated with "
            f"demos={demos.name}: expected demos=synthetic (the spread of the "
            "demonstrations' box starts); for recorded demonstrations give distribution=normal with "
            "pos_mm and yaw_deg"
        )
    m, deg = task.held_spread
    sm, sdeg = task.held_sigma
    return DemoSpread(float(sm), float(sdeg), float(m), float(deg))


def displacement_sigma(cfg: Displacement, demonstrated: DemoSpread | None = None) -> tuple[float, float]:
    """(x, y mm, yaw deg) scale of the displacements: the configured values, or for 'demonstrated' the
    demonstrations' standard deviation (normal and uniform parts together), times ``scale``."""
    if cfg.distribution != "demonstrated":
        return cfg.pos_mm * cfg.scale, cfg.yaw_deg * cfg.scale
    d = demonstrated
    if d is None:
        raise ConfigError(
            "config error: replay.displacement.distribution=demonstrated: the demonstrations' spread "
            "is not known here (expected demos=synthetic)"
        )
    return (
        1e3 * np.hypot(d.sigma_m, d.spread_m / np.sqrt(3.0)) * cfg.scale,
        float(np.hypot(d.sigma_deg, d.spread_deg / np.sqrt(3.0))) * cfg.scale,
    )


# the blocks of the deterministic sweep: which of [dx, dy, dyaw] each one moves
SWEEP_BLOCKS: tuple[tuple[str, tuple[float, float, float]], ...] = (
    ("x", (1.0, 0.0, 0.0)),
    ("y", (0.0, 1.0, 0.0)),
    ("yaw", (0.0, 0.0, 1.0)),
    ("xyz", (1.0, 1.0, 1.0)),
)


def sweep_axes(cfg: Displacement, n: int) -> list[str]:
    """The axis block of each of n sweep trials ("x", "y", "yaw", "xyz"), in trial order."""
    return [SWEEP_BLOCKS[(i // cfg.levels) % len(SWEEP_BLOCKS)][0] for i in range(n)]


def sample_displacements(
    cfg: Displacement, n: int, rng: np.random.Generator, demonstrated: DemoSpread | None = None
) -> np.ndarray:
    """(n, 3) [dx m, dy m, dyaw rad]; 'demonstrated' needs the demonstrations' spread."""
    if cfg.distribution == "demonstrated":
        if demonstrated is None:
            raise ConfigError(
                "config error: replay.displacement.distribution=demonstrated: the demonstrations' "
                "spread is not known here (expected demos=synthetic)"
            )
        if cfg.seed is not None:
            rng = np.random.default_rng(cfg.seed)
        d = demonstrated
        sig = np.array([d.sigma_m, d.sigma_m, np.radians(d.sigma_deg)])
        half = np.array([d.spread_m, d.spread_m, np.radians(d.spread_deg)])
        return (rng.normal(0.0, 1.0, (n, 3)) * sig + rng.uniform(-1.0, 1.0, (n, 3)) * half) * cfg.scale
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
