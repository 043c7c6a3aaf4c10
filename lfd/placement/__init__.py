"""Optimal robot base placement: candidate bases scored by the batched PMP solution."""

from pathlib import Path

import numpy as np

from lfd.artefacts import MANIFEST
from lfd.errors import InputError

HEATMAP = "placement_heatmap.png"


def require_feasible(placement, consumer: str, stage_dir: Path | None = None):
    """The placement, if it found a feasible base; else the one-line error every consumer gives, naming
    the files of the placement result in ``stage_dir`` that say why (those that exist: a run that stops
    here writes no summary.json and publishes no figures)."""
    if not (np.asarray(placement.feasible).any() and np.isfinite(placement.q).all()):
        n = int(np.asarray(placement.feasible).size)
        files = (
            []
            if stage_dir is None
            else [
                f"{p}{note}"
                for p, note in (
                    (Path(stage_dir) / MANIFEST, " (summary.infeasible_reasons)"),
                    (Path(stage_dir) / "figures" / HEATMAP, ""),
                )
                if p.exists()
            ]
        )
        see = f"see {' and '.join(files)}" if files else "see the placement stage's infeasible_reasons"
        raise InputError(
            f"placement: none of the {n} candidate bases is feasible ({see}); {consumer} needs one: "
            f"widen base_optimiser.x_range/y_range, relax err_pos_max_mm/keep_out_radius, or check "
            f"the reference"
        )
    return placement
