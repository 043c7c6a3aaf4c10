"""The task's phase windows on the reference clock, from the demonstrations' phase boundaries.

A synthetic demonstration's ground truth holds its phases (``phase_names``, ``phase_t0``,
``phase_t1``: s on the trial's clock, which starts at the trial's first sample as the reference's
does). The window of a phase on the reference clock is the mean of its boundaries over the
demonstrations (time-indexed demonstrations: ``regressor.align=none``, the default; under
``phase`` alignment each trial's boundaries are scaled onto the mean duration first). The replay
runs on the same clock, so the windows apply to it too. Recorded demonstrations carry no phases:
then there are no windows and the phase-windowed statistics say so.
"""

from __future__ import annotations

import numpy as np


def demo_phases(recordings, align: str = "none") -> dict[str, tuple[float, float]] | None:
    """{phase: (t0, t1)} on the reference clock (mean over the demonstrations that have the phase),
    or None if no recording has phase boundaries. A phase of zero length in every trial is left out."""
    per: dict[str, list[tuple[float, float]]] = {}
    recs = [r for r in recordings if "phase_names" in (getattr(r, "truth", None) or {})]
    if not recs:
        return None
    durations = [float(r.t[-1] - r.t[0]) for r in recs]
    mean_d = float(np.mean(durations))
    for r, d in zip(recs, durations):
        scale = mean_d / d if align == "phase" and d > 0 else 1.0
        t_start = float(r.t[0])
        for name, a, b in zip(r.truth["phase_names"].tolist(), r.truth["phase_t0"], r.truth["phase_t1"]):
            per.setdefault(str(name), []).append(((float(a) - t_start) * scale, (float(b) - t_start) * scale))
    out = {}
    for name, spans in per.items():
        a = float(np.mean([s[0] for s in spans]))
        b = float(np.mean([s[1] for s in spans]))
        if b > a:
            out[name] = (a, b)
    return out


def span(phases: dict | None, first: str, last: str | None = None) -> tuple[float, float] | None:
    """The window from the start of ``first`` to the end of ``last`` (default: ``first``), or None."""
    last = last or first
    if not phases or first not in phases or last not in phases:
        return None
    return (phases[first][0], phases[last][1])


def window_mask(t: np.ndarray, window: tuple[float, float] | None) -> np.ndarray:
    t = np.asarray(t, float)
    if window is None:
        return np.zeros(len(t), bool)
    return (t >= window[0]) & (t <= window[1])
