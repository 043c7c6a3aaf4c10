"""Example plugin: a moving-average pose filter.  Copy this file to start your own.

A plugin is any ``.py`` file in ``plugins/`` (or in a folder listed in ``plugin_dirs``), or a module
an installed package exposes under the entry point group ``lfd.plugins``.  Importing it must call
``@register(kind, name, Params)``; that alone makes it selectable on the command line:

    lfd filter=moving_average filter.window=9

and its parameters are validated like every built-in's (``filter.windw=9`` is refused, with the
allowed keys listed).  Three steps:

1. a parameter model: subclass ``lfd.registry.Params`` (pydantic, unknown keys refused) or the
   params of the implementation you extend, with ranges (``Field(ge=...)``) and descriptions;
2. the implementation: a class whose ``__init__`` takes that model; implement the interface of its
   kind (here ``lfd.mocap.filters.PoseFilter``: ``fit`` per frame, ``smooth`` over time);
3. ``@register("filter", "moving_average", MovingAverageParams)`` on it.

This one reuses the built-in processing chain (label checks, {R} from its markers, outlier and
swap rejection, gap filling) and the closed-form Kabsch fit, and replaces the temporal step by a
centred moving average over ``window`` frames inside each contiguous valid segment: positions
averaged, rotations by the chordal L2 mean (the average of the matrices projected back onto SO(3),
close to the Karcher mean for the small spread inside a window).
"""

from __future__ import annotations

import numpy as np
from pydantic import Field

from lfd.geometry import project_to_so3
from lfd.mocap.filters import FilterParams, KabschFilter
from lfd.registry import register


class MovingAverageParams(FilterParams):
    window: int = Field(7, ge=1, le=999, description="frames in the centred window (odd: centred exactly)")


def moving_average(x: np.ndarray, window: int) -> np.ndarray:
    """Centred moving average along axis 0, the window shrinking at the ends (no padding bias)."""
    n = x.shape[0]
    half = window // 2
    c = np.concatenate([np.zeros((1, *x.shape[1:])), np.cumsum(x, axis=0)])
    lo = np.clip(np.arange(n) - half, 0, n)
    hi = np.clip(np.arange(n) + half + 1, 0, n)
    shape = (-1,) + (1,) * (x.ndim - 1)
    return (c[hi] - c[lo]) / (hi - lo).reshape(shape)


@register("filter", "moving_average", MovingAverageParams)
class MovingAverageFilter(KabschFilter):
    """Kabsch per frame, then a moving average over time (SE(3): positions and chordal rotation mean)."""

    params: MovingAverageParams

    def smooth(self, t, T, segments):
        out = T.copy()
        for a, b in segments:  # each contiguous valid segment on its own: never average across a gap
            seg = T[a:b]
            out[a:b, :3, 3] = moving_average(seg[:, :3, 3], self.params.window)
            out[a:b, :3, :3] = project_to_so3(moving_average(seg[:, :3, :3], self.params.window))
        return out

    def smooth_scalar(self, t, x, segments):
        out = x.copy()
        for a, b in segments:
            out[a:b] = moving_average(x[a:b], self.params.window)
        return out
