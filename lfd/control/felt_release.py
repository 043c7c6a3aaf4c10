"""A release that waits to feel the floor (``task.release.mode=felt``): the fingers open only once the held
part presses on the fixed part.

The replay's fingers open where the reference opens them: at the planned seated height. Where the part
sits a little higher in the robot's hand than in the person's, it is let go above the floor and drops onto
it (a 20 mm peg 1 mm above the hole's floor lands at ~0.14 m/s and sinks into it by that speed times the
contact's time constant). The gate holds the reference's clock at the last sample before the fingers
start to open and moves the tool on down at ``descent_mm_s`` until the F/T sensor at {R}, as the robot
reads it (the policies' :class:`lfd.control.adaptation.Observation`: tared, filtered, ``latency_s``
late), says the part presses {R} down harder than ``press_N`` and the tool, as its joints say, has
stopped going down (a peg rubbing down the hole's wall presses {R} too, but follows the tool); at most
``wait_s``, then the fingers open as planned. While the fingers open the tool keeps its height. The
simulator's contact state is never read.

The runner (``lfd.sim.adapter``) applies the gate after the trial's policy (``adaptation=none`` too): the
clock runs no faster than the gate allows and the gate's descent adds to the policy's correction. While
the gate holds, the policy is not asked: its correction stays as it was (a force servo such as
``wrench_servo`` would otherwise lift the tool against the press the gate waits for).
"""

from __future__ import annotations

import numpy as np

from lfd.control.adaptation import Observation

# the tool keeps its height until each finger is this far (m) off the part, and this long (s) after the
# command gets there (the fingers' servo follows the command)
CLEAR_M, CLEAR_LAG_S = 0.001, 0.05


def release_room_s(task) -> float:
    """The room a felt release needs for its held clock (its longest wait, with a period to spare), s."""
    return float(task.release.wait_s) + 0.1 if task.release.mode == "felt" else 0.0


def gate_for(task, grip: np.ndarray, t_ctrl: np.ndarray, period_s: float, ref_pose, dt: float):
    """The trial's :class:`ReleaseGate` (None: the planned release, or a finger command that never opens);
    ``grip`` the finger command on the control clock ``t_ctrl`` (step ``dt``), ``ref_pose(tau)`` the reference
    tool pose in {R}."""
    if task.release.mode != "felt" or (k := opening_sample(grip)) is None:
        return None
    contact = (task.gripper.open_width - task.part_width) / 2  # finger travel where the pads meet the part
    clear = clear_sample(grip, k, contact, CLEAR_M, int(round(CLEAR_LAG_S / dt)))
    return ReleaseGate(task.release, k, float(t_ctrl[k]), period_s, clear, lambda tau: float(ref_pose(tau)[2, 3]), dt)


def opening_sample(grip: np.ndarray) -> int | None:
    """The last control sample before the finger command starts to open from its closed value (None: it
    never closes and opens)."""
    g = np.asarray(grip, float)
    if len(g) < 2:
        return None
    k_max = int(np.argmax(g))
    falls = np.flatnonzero(np.diff(g[k_max:]) < -1e-12)
    return k_max + int(falls[0]) if falls.size else None


def clear_sample(grip: np.ndarray, after: int, contact: float, margin: float, lag: int) -> int:
    """The first control sample after ``after`` at which the finger command is ``margin`` (m of travel) short
    of the part's surface (``contact``), plus ``lag`` samples for the fingers to get there; the end without one."""
    g = np.asarray(grip, float)
    k = np.flatnonzero(g[after:] < contact - margin)
    return min(after + int(k[0]) + lag, len(g) - 1) if k.size else len(g) - 1


class ReleaseGate:
    """One trial's felt release. ``s_hold``: the clock position (control samples) the clock is held at,
    ``tau_hold`` the reference time there (s); ``s_clear`` where the opening fingers have left the part;
    ``ref_z(tau)`` the reference tool's height in {R} (m). :attr:`z_offset`: the gate's correction of the
    tool's height (m): its descent while it waits, less the reference's rise until the fingers are clear."""

    STALL_PERIODS = 3

    def __init__(self, rule, s_hold: int, tau_hold: float, period_s: float, s_clear: int, ref_z, dt: float):
        self.rule = rule
        self.s_hold, self.tau_hold, self.period_s = s_hold, tau_hold, period_s
        self.s_clear, self.ref_z, self.dt = s_clear, ref_z, dt
        self.state = "carry"  # carry -> hold -> opening (the fingers open, the tool stays) -> released
        self.since: float | None = None
        self.dz = 0.0  # the descent so far (m, negative: down in {R})
        self.stay = 0.0  # cancels the reference's rise while the fingers open (m, <= 0)
        self.z_hold: float | None = None
        self.z_meas: list[float] = []  # the measured tool's height at each call of the hold, m

    @property
    def z_offset(self) -> float:
        return self.dz + self.stay

    def window(self) -> tuple[float, float]:
        """The reference clock's span in which the gate looks: a period before the hold to the fingers' clearing."""
        return self.tau_hold - 2 * self.period_s, self.tau_hold + (self.s_clear - self.s_hold) * self.dt + self.period_s

    def pressed(self, obs: Observation) -> float | None:
        """The mean F_z (N) of this period's samples when it presses {R} down harder than ``press_N``, else None."""
        if not len(obs.wrench):
            return None
        fz = float(obs.wrench[:, 2].mean())
        return fz if fz < -self.rule.press_N else None

    def stalled(self) -> bool:
        """The measured tool went down less than a quarter of the commanded descent over the last
        ``STALL_PERIODS`` periods: the part stands on something (a part rubbing down a wall follows the tool)."""
        n = self.STALL_PERIODS
        if self.rule.descent_mm_s <= 0:
            return True  # nothing commanded to stall against: the press alone
        if len(self.z_meas) <= n:
            return False
        went = self.z_meas[-1 - n] - self.z_meas[-1]
        return went < 0.25 * self.rule.descent_mm_s * 1e-3 * self.period_s * n

    def __call__(self, obs: Observation, s: float, steps: int, events: list) -> float:
        """The largest clock rate this period allows (1: no limit); moves :attr:`z_offset`, logs its events."""
        if self.state == "released":
            return 1.0
        if self.state == "opening":
            if s >= self.s_clear:
                self.state, self.stay = "released", 0.0
                return 1.0
            # the tool stays at the hold's height while the fingers open: the reference's rise at the end of
            # this period cancelled (a retreat that starts before the pads are clear would lift the part)
            self.stay = -max(0.0, self.ref_z(obs.tau + steps * self.dt) - self.z_hold)
            return 1.0
        if self.state == "carry":
            if s + steps <= self.s_hold:
                return 1.0
            self.state, self.since = "hold", obs.t
            return max(0.0, (self.s_hold - s) / steps)  # run up to the hold and stop there
        self.z_meas.append(float(obs.T_R_E[2, 3]))
        fz = self.pressed(obs)
        if fz is not None and self.stalled():
            self._release(obs, events, "release felt", fz)
            return 1.0
        if obs.t - self.since >= self.rule.wait_s - 1e-9:
            self._release(obs, events, "release not felt", None)
            return 1.0
        self.dz -= self.rule.descent_mm_s * 1e-3 * self.period_s
        return 0.0

    def _release(self, obs: Observation, events: list, what: str, fz: float | None) -> None:
        self.state = "opening"
        self.z_hold = self.ref_z(self.tau_hold)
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
