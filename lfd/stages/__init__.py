"""The pipeline's stages, one module per stage, named as the user types it in ``stages=[...]``; a stage's
parts that are concepts of their own sit beside it as ``<stage>_<part>.py`` (``replay_plan``, ``replay_summary``).

Each module exports ``SPEC`` (name, config sections it reads, stages it needs, stages whose artefacts it
uses when they ran, its function).
``SPECS`` is the one ordered stage list of the code: the runner, the config's ``stages`` check
and the viewer all take it from here.
"""

from __future__ import annotations

from lfd.stage import StageSpec
from lfd.stages import analysis, calibration, demos, filter, placement, regressor, replay

SPECS: tuple[StageSpec, ...] = tuple(
    m.SPEC for m in (demos, filter, regressor, placement, calibration, replay, analysis)
)
NAMES: tuple[str, ...] = tuple(s.name for s in SPECS)
