"""Online adaptation of the replay (registry kind ``adaptation``): the robot corrects its reference from
the wrench it feels.

A policy is called every ``period_s`` during a trial with an :class:`Observation` (the F/T sensor's
tared samples at {R} since the last call, through the same sensor model as the demonstrations' and
``latency_s`` late; the measured joints and the tool pose they imply; where the reference is) and
returns a :class:`Command`:

- ``offset`` (6,): a rigid correction of the reference tool pose in {R}, [dx, dy, dz] m and a rotation
  vector [rx, ry, rz] rad, applied about the tool point: T_R_E' = (offset) T_R_E;
- ``rate``: how fast the reference's clock runs now, in [0, 1] (0 holds the reference where it is:
  the gripper's schedule and the payload compensation follow the same clock, so a hold before the
  release keeps the box in the hand).

The runner (``lfd.sim.adapter``) turns the command into joint targets for the controller, which stays
in charge with the torque-limit filter after it: the offset is clipped to ``max_offset_mm`` /
``max_offset_deg`` and the rate to [0, 1] whatever a policy returns, and the offset's change per call
to ``max_step_mm`` / ``max_step_deg``. A trial with an adaptation has room for ``extra_s`` more than
without (for a held clock) and ends once its clock has run through the plain trial past the policy's
window; ``adaptation=none`` installs nothing (the replay is the same to the bit) unless the task's release
is felt (``task.release.mode=felt``, :mod:`lfd.control.felt_release`: the runner then holds the clock for it).

A policy that only acts in part of the trial says so with :meth:`Adaptation.window` (the span of the
reference clock it is called in); outside it the runner costs almost nothing.

Every command is logged per trial (time, reference clock, offset, rate) with the policy's ``state``
string and its ``events`` list (dicts: what it detected and did), in the replay summary.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from pydantic import Field

from lfd.registry import Params, register


class AdaptationParams(Params):
    """What every policy shares: its rate, the sensor's latency and the runner's bounds."""

    period_s: float = Field(
        0.01, ge=0.001, le=0.1, description="the policy runs every period_s (rounded to whole control periods), s"
    )
    latency_s: float = Field(
        0.002, ge=0, le=0.1, description="the F/T samples reach the policy this late (transport), s"
    )
    extra_s: float = Field(
        3.0,
        ge=0,
        le=30,
        description="room for a held clock: a trial runs at most this much longer than without "
        "adaptation (it ends once its clock has run through the plain trial), s",
    )
    max_offset_mm: float = Field(10.0, ge=0, le=50, description="|translation| of the correction at most, mm")
    max_offset_deg: float = Field(5.0, ge=0, le=30, description="|rotation| of the correction at most, deg")
    max_step_mm: float = Field(0.5, gt=0, le=10, description="the translation changes at most this much per call, mm")
    max_step_deg: float = Field(0.5, gt=0, le=10, description="the rotation changes at most this much per call, deg")


def nearest_index(t: np.ndarray, x: float) -> int:
    """The sample of the increasing clock t that a reading at x takes: the first at or after x, the last
    one past the end (a plain min: called every period, np.clip on a scalar costs more than the search)."""
    return min(int(np.searchsorted(t, x)), len(t) - 1)


@dataclass
class AdaptContext:
    """What a policy knows about a trial before it starts (:meth:`reset`)."""

    t_ref: np.ndarray  # (T,) the reference clock, s
    T_R_E_ref: np.ndarray  # (T, 4, 4) the reference tool poses in {R} (the controller's model)
    d_ref: np.ndarray  # (T,) the reference finger distance, m
    t_grasp: float | None  # reference time the grasp closes (None: the path never closes), s
    t_release: float | None  # reference time it opens again, s
    wrench_t: np.ndarray | None  # (W,) clock of the demonstrations' wrench statistics (None: demos without F/T)
    wrench_mean: np.ndarray | None  # (W, 6) on {R}
    wrench_cov: np.ndarray | None  # (W, 6, 6)
    task: object  # the task (lfd.world.task.TaskBase): the parts' geometry in its generic vocabulary
    period_s: float  # the call period, s
    sensor_rate_hz: float

    def ref_pose(self, tau: float) -> np.ndarray:
        """(4, 4) reference tool pose at reference time tau (the nearest sample)."""
        return self.T_R_E_ref[nearest_index(self.t_ref, tau)]

    def demo_wrench(self, tau: float) -> tuple[np.ndarray, np.ndarray] | None:
        """(mean (6,), cov (6, 6)) of the demonstrations' wrench at reference time tau, or None."""
        if self.wrench_mean is None:
            return None
        i = nearest_index(self.wrench_t, tau)
        return self.wrench_mean[i], (None if self.wrench_cov is None else self.wrench_cov[i])


@dataclass
class Observation:
    """What a policy sees at one call."""

    t: float  # the trial's control clock (reference time of a trial that never held), s
    tau: float  # where the reference's clock is, s
    ts: np.ndarray  # (m,) times of the F/T samples that arrived since the last call, s
    wrench: np.ndarray  # (m, 6) their wrench on {R} in {R} (tared), N and N*m
    q: np.ndarray  # (7,) measured joints
    T_R_E: np.ndarray  # (4, 4) the tool pose the measured joints imply (the controller's model and base)
    T_R_E_ref: np.ndarray  # (4, 4) the reference tool pose at tau, before the correction
    offset: np.ndarray  # (6,) the correction applied now
    grasped: bool  # the reference holds the gripper closed at tau


@dataclass
class Command:
    offset: np.ndarray = field(default_factory=lambda: np.zeros(6))  # (6,) [m, m, m, rad, rad, rad] in {R}
    rate: float = 1.0  # reference clock speed in [0, 1]


class Adaptation:
    """Base of the policies: ``active`` False installs nothing (``none``); ``state`` and ``events`` are logged."""

    active = True

    def __init__(self, params: AdaptationParams):
        self.params = params
        self.state = "idle"
        self.events: list[dict] = []

    def reset(self, ctx: AdaptContext) -> None:
        """Before each trial: keep the trial's context (reference, grasp and release times, task); state idle,
        no events."""
        self.ctx = ctx
        self.state = "idle"
        self.events = []

    def __call__(self, obs: Observation) -> Command:
        """The correction for this observation; the base keeps the current offset at the full clock rate."""
        return Command(offset=obs.offset.copy())

    def window(self) -> tuple[float, float]:
        """The span of the reference clock (s) in which the policy is called (after :meth:`reset`). Outside
        it the runner keeps the last offset, runs the clock at full rate and calls nothing; the first
        call after it hands over every F/T sample since the last one. Default: the whole trial."""
        return -math.inf, math.inf

    def grasp_window(self, after_release_s: float = 0.5) -> tuple[float, float]:
        """From the grasp to ``after_release_s`` after the release (a policy for the carried part)."""
        c = self.ctx
        if c.t_grasp is None:
            return -math.inf, math.inf
        return c.t_grasp, (c.t_release if c.t_release is not None else math.inf) + after_release_s

    def event(self, obs: Observation, what: str, **info) -> None:
        """Log an event ``what`` at the observation's time (the trial's summary lists them)."""
        self.events.append({"t": round(float(obs.t), 4), "tau": round(float(obs.tau), 4), "event": what, **info})


@register("adaptation", "none", params=AdaptationParams)
class NoAdaptation(Adaptation):
    """The replay as planned: no hook is installed."""

    active = False


def seated_height(ctx: AdaptContext) -> float:
    """z in {R} of the reference's tool where the grasp opens (the seated pose), m."""
    if ctx.t_release is None:
        return float(ctx.T_R_E_ref[:, 2, 3].min())
    return float(ctx.ref_pose(ctx.t_release)[2, 3])


def approach_time(ctx: AdaptContext, margin: float) -> float:
    """The first reference time from the grasp on at which the carried part can touch the fixed part: the
    reference tool less than the hole's depth above its seated height and within the fixed part's outer
    footprint widened by half the held part, both with ``margin`` (m) to spare (at the latest the release); the
    grasp's time without a release."""
    if ctx.t_grasp is None or ctx.t_release is None:
        return -math.inf if ctx.t_grasp is None else ctx.t_grasp
    task = ctx.task
    d = ctx.T_R_E_ref[:, :3, 3] - ctx.ref_pose(ctx.t_release)[:3, 3]
    reach = task.outer_half + 0.5 * task.part_width + margin
    near = (
        (ctx.t_ref >= ctx.t_grasp)
        & (d[:, 2] < task.depth + margin)
        & (np.abs(d[:, 0]) < reach)
        & (np.abs(d[:, 1]) < reach)
    )
    k = np.flatnonzero(near)
    return float(ctx.t_ref[k[0]]) if k.size else ctx.t_grasp  # none: a release before the grasp


class CarriedPartPolicy(Adaptation):
    """Base of the policies that act on the carried part where it can touch the fixed part: called from the
    reference's approach (:func:`approach_time`, ``APPROACH_MARGIN`` to spare) to 0.5 s after the release
    (:meth:`Adaptation.grasp_window`). Before the approach nothing touches {R} (the sensor sees its noise),
    so nothing is missed; the first call gets every sample since the tare."""

    APPROACH_MARGIN = 0.02  # m: the in-hand offsets, the tracking lag and the calibration's residual, with room

    def window(self) -> tuple[float, float]:
        """From when the carried part can first touch the fixed part to just after the release."""
        lo, hi = self.grasp_window()
        return max(lo, approach_time(self.ctx, self.APPROACH_MARGIN)), hi
