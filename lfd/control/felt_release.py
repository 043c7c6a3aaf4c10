"""A release that waits to feel the floor (``task.release.mode=felt``): the fingers open only once the held
part presses on the fixed part.

The replay's fingers open where the reference opens them: at the planned seated height. Where the part
sits a little higher in the robot's hand than in the person's, it is let go above the floor and drops onto
it (a 20 mm peg 1 mm above the hole's floor lands at ~0.14 m/s and sinks into it by that speed times the
contact's time constant). The gate holds the reference's clock at the last sample before the fingers
start to open and moves the tool on down at ``descent_mm_s`` until the F/T sensor at {R}, as the robot
reads it (the policies' :class:`lfd.control.adaptation.Observation`: tared, filtered, ``latency_s``
late), says the part presses {R} down harder than ``press_N``; at most ``wait_s``, then the fingers open
as planned. A part that already presses when the clock gets there is let go without a hold. The
simulator's contact state is never read.

The runner (``lfd.sim.adapter``) applies the gate after the trial's policy (``adaptation=none`` too): the
clock runs no faster than the gate allows and the gate's descent adds to the policy's correction.
"""

from __future__ import annotations

import numpy as np

from lfd.control.adaptation import Observation


def opening_sample(grip: np.ndarray) -> int | None:
    """The last control sample before the finger command starts to open from its closed value (None: it
    never closes and opens)."""
    g = np.asarray(grip, float)
    if len(g) < 2:
        return None
    k_max = int(np.argmax(g))
    falls = np.flatnonzero(np.diff(g[k_max:]) < -1e-12)
    return k_max + int(falls[0]) if falls.size else None


class ReleaseGate:
    """One trial's felt release. ``s_hold``: the clock position (control samples) the clock is held at;
    ``tau_hold`` the reference time there, s; ``dz`` the descent so far (m, negative: down in {R})."""

    def __init__(self, rule, s_hold: int, tau_hold: float, period_s: float):
        self.rule = rule
        self.s_hold, self.tau_hold, self.period_s = s_hold, tau_hold, period_s
        self.state = "carry"  # carry -> hold -> released
        self.since: float | None = None
        self.dz = 0.0

    def window(self) -> tuple[float, float]:
        """The reference clock's span in which the gate looks (one period either side of the hold)."""
        return self.tau_hold - 2 * self.period_s, self.tau_hold + self.period_s

    def pressed(self, obs: Observation) -> float | None:
        """The mean F_z (N) of this period's samples when it presses {R} down harder than ``press_N``, else None."""
        if not len(obs.wrench):
            return None
        fz = float(obs.wrench[:, 2].mean())
        return fz if fz < -self.rule.press_N else None

    def __call__(self, obs: Observation, s: float, steps: int, events: list) -> float:
        """The largest clock rate this period allows (1: no limit); moves ``dz`` and logs its events."""
        if self.state == "released":
            return 1.0
        fz = self.pressed(obs)
        if self.state == "carry":
            if s + steps <= self.s_hold:
                return 1.0
            if fz is not None:  # already pressing: let go as planned
                self._release(obs, events, "release felt", fz)
                return 1.0
            self.state, self.since = "hold", obs.t
            return max(0.0, (self.s_hold - s) / steps)  # run up to the hold and stop there
        if fz is not None:
            self._release(obs, events, "release felt", fz)
            return 1.0
        if obs.t - self.since >= self.rule.wait_s - 1e-9:
            self._release(obs, events, "release not felt", None)
            return 1.0
        self.dz -= self.rule.descent_mm_s * 1e-3 * self.period_s
        return 0.0

    def _release(self, obs: Observation, events: list, what: str, fz: float | None) -> None:
        self.state = "released"
        waited = 0.0 if self.since is None else obs.t - self.since
        events.append(
            {
                "t": round(float(obs.t), 4),
                "tau": round(float(obs.tau), 4),
                "event": what,
                "waited_s": round(float(waited), 4),
                "descent_mm": round(-self.dz * 1e3, 4),
                "Fz_N": None if fz is None else round(fz, 3),
            }
        )
