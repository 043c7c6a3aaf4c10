"""How often a signal reverses direction by more than a threshold (the ripple of a regressed mean).

``reversals(x, threshold)`` counts the turns of x (T,) with hysteresis: a turn counts once the signal
has come back from its last extreme by more than ``threshold`` (so noise below it never counts).
Used to compare a regressor's mean with the demonstrations' time-wise mean (docs/regressors.md).
"""

from __future__ import annotations

import numpy as np


def reversals(x: np.ndarray, threshold: float) -> int:
    """Direction changes of x (T,) larger than ``threshold`` (same units as x)."""
    x = np.asarray(x, float)
    if len(x) < 2:
        return 0
    n, d, ext = 0, 0, float(x[0])
    for v in x[1:].tolist():
        if d == 0:
            if abs(v - ext) > threshold:
                d, ext = (1 if v > ext else -1), v
        elif d * (v - ext) > 0:
            ext = v
        elif d * (ext - v) > threshold:
            n, d, ext = n + 1, -d, v
    return n


def reversals_per_column(Y: np.ndarray, thresholds) -> list[int]:
    """reversals() of every column of Y (T, F), one threshold per column."""
    Y = np.asarray(Y, float)
    return [reversals(Y[:, j], float(th)) for j, th in enumerate(np.broadcast_to(thresholds, Y.shape[1:]))]
