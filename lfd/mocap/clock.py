"""Plausibility of a recording's clock: a duration and a frame rate a motion capture can have, and
no restart inside one file.

A time column in milliseconds read as seconds makes a 10 s trial 9,992 s long at 0.12 Hz; a C3D
whose POINT:RATE is 1e6 makes it 1.2 ms long; two takes concatenated into one file restart their
clock half-way, which sorting the timestamps would interleave into one nonsense trial. Each is
refused here with one line naming the file, the value and the configured range.
"""

from __future__ import annotations

import numpy as np

from lfd.errors import InputError

# a backward step longer than this many frame periods is a restart, not jitter (the filter's
# timestamp repair handles jitter: a few swapped or duplicated frames)
RESTART_FRAMES = 10


def check_clock(rec, duration_s: tuple[float, float], rate_hz: tuple[float, float]):
    """Return ``rec`` unchanged if its marker clock is plausible, else raise InputError (one line)."""
    name = rec.source or f"trial {rec.trial}"
    t = np.asarray(rec.t, float)
    d = np.diff(t)
    fwd = d[d > 0]
    if not fwd.size:
        raise InputError(f"{name}: time never increases (t={t[0]:.6g} s throughout); expected a clock in s")
    dt = float(np.median(fwd))
    back = np.flatnonzero(d < -RESTART_FRAMES * dt)
    if back.size:
        i = int(back[0])
        raise InputError(
            f"{name}: clock restarts at frame {i + 1} (t={t[i]:.6g} s then {t[i + 1]:.6g} s): two takes "
            "in one file?; expected one trial per file with one increasing clock (split the file)"
        )
    rate = 1.0 / dt
    duration = float(t.max() - t.min())
    lo, hi = rate_hz
    if not lo <= rate <= hi:
        hint = " (time in ms? expected s)" if lo <= rate * 1e3 <= hi else ""
        raise InputError(f"{name}: frame rate {rate:.6g} Hz{hint}; expected demos.rate_hz in [{lo:g}, {hi:g}] Hz")
    lo, hi = duration_s
    if not lo <= duration <= hi:
        raise InputError(
            f"{name}: duration {duration:.6g} s at {rate:.6g} Hz; expected demos.duration_s in [{lo:g}, {hi:g}] s"
        )
    return rec
