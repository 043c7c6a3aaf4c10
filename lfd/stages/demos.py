"""Stage ``demos``: the demonstrations, from the chosen ``demos`` implementation (synthetic, c3d,
csv, npz or a plugin) -> artefacts ``{"recordings": [MarkerRecording, ...]}``."""

from __future__ import annotations

from lfd import registry
from lfd.stage import StageResult, StageSpec


def run_demos(ctx, inputs: dict) -> StageResult:
    return registry.build("demos", ctx.cfg.demos)(ctx)


SPEC = StageSpec("demos", ("demos", "task", "markers", "ft_sensor"), (), run_demos)
