"""Regressor ``oracle``: ``gmr``'s reference, which a replay in new situations moves with the observed box.

In the nominal situation it is ``gmr`` (same fit, same reference). With ``replay.situations`` on,
the replay moves its mean rigidly with the mocap's estimate of the box until the grasp and blends
it back into {R} over the first half of the carry (``lfd.sim.situation_references.oracle_reference``): the
rigid-transform baseline a task-parameterised model is measured against.
"""

from __future__ import annotations

from lfd.registry import register
from lfd.stats.regressors import GMRParams, GMRRegressor


@register("regressor", "oracle", params=GMRParams)
class OracleRegressor(GMRRegressor):
    """``gmr``'s fit under its own name (the replay recognises the reference by it)."""
