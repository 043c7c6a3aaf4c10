"""Joint velocity from encoder readings: what a Gen3 user's 1 kHz loop runs.

The encoders give positions (quantised, noisy, and on an elastic joint the motor side: the link
angle plus tau / k). The velocity is their backward difference through a first-order low-pass of
cutoff ``cutoff_hz``:

    v_raw[k] = (q[k] - q[k-1]) / dt
    v[k]     = v[k-1] + a (v_raw[k] - v[k-1]),   a = 1 - exp(-2 pi cutoff_hz dt)

On an elastic joint the reading carries tau / k, so the difference feeds the applied torque's rate
back through the damping D: per control step a gain of about a D / (k dt) on the torque's change.
Near 1 that loop rings at the control rate (a 150 Hz cutoff with D = 20 N m s/rad on k = 1e4 N m/rad
limit-cycled, held only by the torque-rate limit). The cutoff (``controller.velocity_filter_hz``) was
chosen on development robots (docs/concepts.md, "The simulated robot").
"""

from __future__ import annotations

import math

import numpy as np


class VelocityEstimator:
    """Backward difference + first-order low-pass per joint; ``reset(q0)`` starts at rest."""

    def __init__(self, n: int, dt: float, cutoff_hz: float):
        if not (cutoff_hz > 0 and dt > 0):
            raise ValueError(f"VelocityEstimator: cutoff_hz={cutoff_hz} and dt={dt}: expected positive values")
        self.dt = float(dt)
        self.a = 1.0 - math.exp(-2.0 * math.pi * cutoff_hz * dt)
        self.prev = np.zeros(n)
        self.v = np.zeros(n)
        self._raw = np.zeros(n)

    def reset(self, q0: np.ndarray) -> None:
        self.prev[:] = q0
        self.v[:] = 0.0

    def __call__(self, q: np.ndarray) -> np.ndarray:
        """The estimate (n,) after reading ``q``; returns the internal array (overwritten next call)."""
        np.subtract(q, self.prev, out=self._raw)
        self._raw /= self.dt
        self.prev[:] = q
        self._raw -= self.v
        self._raw *= self.a
        self.v += self._raw
        return self.v
