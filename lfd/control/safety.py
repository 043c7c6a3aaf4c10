"""Torque-limit safety filter: every command that reaches the motors is finite, rate limited and
inside the effort limits (the robot's torque limits, ``robot.tau_max``: its URDF's efforts by default).

Order of operations on each command ``tau`` (one control period ``dt``):

1. non-finite entries (NaN, inf) are replaced by the previous output (counted as ``nonfinite``);
2. rate limit: ``|tau - tau_prev| <= rate * dt`` per joint (counted as ``rate``);
3. clip to ``[-limit, limit]`` (counted as ``clip``), applied last so no path can leave the box.

An *intervention* is a control step on which the output differs from the request on any joint.
Counts are kept per joint and per reason; the first ``log_max`` interventions are logged in
``events`` as (step, joint, reason, requested, applied).
"""

from __future__ import annotations

import numpy as np


class TorqueLimitFilter:
    REASONS = ("nonfinite", "rate", "clip")

    def __init__(self, limit, rate: float | np.ndarray | None, dt: float, log_max: int = 200):
        self.limit = np.asarray(limit, dtype=float).copy()
        if self.limit.ndim != 1 or np.any(~np.isfinite(self.limit)) or np.any(self.limit <= 0):
            raise ValueError(f"torque limits must be a finite positive vector, got {limit!r}")
        n = self.limit.size
        if rate is None:
            self.step_max = np.full(n, np.inf)
        else:
            r = np.broadcast_to(np.asarray(rate, dtype=float), (n,))
            if np.any(r <= 0):
                raise ValueError(f"rate limit must be positive (N*m/s), got {rate!r}")
            self.step_max = r * float(dt)
        self.dt = float(dt)
        self.log_max = int(log_max)
        self.reset(np.zeros(n))

    def reset(self, tau0=None) -> None:
        n = self.limit.size
        t0 = np.zeros(n) if tau0 is None else np.asarray(tau0, dtype=float)
        self.prev = np.clip(np.where(np.isfinite(t0), t0, 0.0), -self.limit, self.limit)
        self.step = 0
        self.interventions = 0  # control steps with any change
        self.counts = {r: np.zeros(n, dtype=np.int64) for r in self.REASONS}
        self.events: list[tuple[int, int, str, float, float]] = []
        self._lo = np.empty(n)
        self._hi = np.empty(n)
        self._neg_limit = -self.limit

    def __call__(self, tau: np.ndarray) -> np.ndarray:
        req = np.asarray(tau, dtype=float)
        prev, lo, hi = self.prev, self._lo, self._hi
        # the rate window intersected with the limits (never empty: prev is inside the limits);
        # clipping to the intersection equals rate limiting and then clipping
        np.subtract(prev, self.step_max, out=lo)
        np.maximum(lo, self._neg_limit, out=lo)
        np.add(prev, self.step_max, out=hi)
        np.minimum(hi, self.limit, out=hi)
        safe = np.clip(req, lo, hi)
        if (safe != req).any():  # NaN compares unequal: handled here too
            safe = self._slow(req)
        self.prev = safe
        self.step += 1
        return safe

    def _slow(self, req: np.ndarray) -> np.ndarray:
        prev = self.prev
        bad = ~np.isfinite(req)
        fin = np.where(bad, prev, req)
        rated = np.minimum(np.maximum(fin, prev - self.step_max), prev + self.step_max)
        safe = np.minimum(np.maximum(rated, -self.limit), self.limit)
        self._record(req, fin, rated, safe, bad if bad.any() else None)
        return safe

    def _record(self, req, fin, rated, safe, bad) -> None:
        self.interventions += 1
        masks = {
            "nonfinite": bad if bad is not None else np.zeros(req.size, bool),
            "rate": rated != fin,
            "clip": safe != rated,
        }
        for reason, m in masks.items():
            if m.any():
                self.counts[reason] += m
                for j in np.flatnonzero(m):
                    if len(self.events) < self.log_max:
                        self.events.append((self.step, int(j), reason, float(req[j]), float(safe[j])))

    def summary(self) -> dict:
        return {
            "interventions": int(self.interventions),
            "steps": int(self.step),
            **{f"{r}_per_joint": self.counts[r].tolist() for r in self.REASONS},
        }
