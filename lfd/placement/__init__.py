"""Optimal robot base placement: candidate bases scored by the batched PMP solution."""
import numpy as np

from lfd.errors import InputError


def require_feasible(placement, consumer: str):
    """The placement, if it found a feasible base; else the one-line error every consumer gives."""
    if not (np.asarray(placement.feasible).any() and np.isfinite(placement.q).all()):
        n = int(np.asarray(placement.feasible).size)
        raise InputError(f"placement: none of the {n} candidate bases is feasible (see summary.json placement."
                         f"infeasible_reasons and the heatmap); {consumer} needs one: widen base_optimiser.x_range/"
                         f"y_range, relax err_pos_max_mm/keep_out_radius, or check the reference")
    return placement
