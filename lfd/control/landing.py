"""Landing on the rim, from the wrench at {R} and the tool's height: what the recovering policies share.

A box that comes down off the hole lands with one bottom edge on the receptacle's rim and carries the
arm's press there (the failures of a plain replay press -10 to -15 N at a tool height of about the
wall's above its seated height); a box that goes in carries nothing but its own weight until it meets
the floor. So a landing is: the grasp closed, the tool higher above the reference's seated height
than ``rim_height_mm``, and the force on {R} pressing down harder than ``land_force_N`` for
``confirm_s``. Where that force acts (its centre of pressure on the rim's plane) says which rim edge
carries the box, i.e. which way the box is off the hole.
"""

from __future__ import annotations

import numpy as np
from pydantic import Field

from lfd.control.adaptation import AdaptationParams, AdaptContext, CarriedPartPolicy, Observation, seated_height


class LandingParams(AdaptationParams):
    """The landing detector's thresholds (shared by ``rim_recovery`` and ``search``)."""

    land_force_N: float = Field(
        4.0, gt=0, description="a landing presses {R} down harder than this (the held part's weight is ~1 N), N"
    )
    confirm_s: float = Field(0.02, ge=0, description="for at least this long, s")
    rim_height_mm: float = Field(
        10.0,
        gt=0,
        description="with the tool at least this much above the reference's seated height (the wall is 25 mm), mm",
    )
    in_height_mm: float = Field(
        6.0, gt=0, description="the held part is in once the tool is less than this above the seated height, mm"
    )


def centre_of_pressure(f: np.ndarray, m: np.ndarray, h: float) -> np.ndarray:
    """(x, y) in {R} where force f (3,) acts on the plane z = h to give moment m (3,) about {R}'s origin, m.

    m = p x f with p = (x, y, h): m_x = y f_z - h f_y, m_y = h f_x - x f_z."""
    fz = f[2] if abs(f[2]) > 1e-6 else -1e-6
    return np.array([(h * f[0] - m[1]) / fz, (m[0] + h * f[1]) / fz])


class LandingDetector:
    """Watches the sensed wrench and the tool's height; ``update`` says whether the held part sits on the rim now."""

    def __init__(self, params: LandingParams, ctx: AdaptContext):
        self.p = params
        self.z_seat = seated_height(ctx)
        self.h_rim = float(ctx.task.depth)
        self.since: float | None = None  # when the press above the rim began
        self.wrench = np.zeros(6)  # mean wrench of the last call's samples
        self.window: list[np.ndarray] = []  # the samples since the press began (the landing's signature)

    def height(self, obs: Observation) -> float:
        """The tool above the reference's seated height, m."""
        return float(obs.T_R_E[2, 3] - self.z_seat)

    def pressing(self, obs: Observation) -> bool:
        """The last samples press {R} down harder than the threshold."""
        if len(obs.wrench):
            self.wrench = obs.wrench.mean(axis=0)
        return bool(self.wrench[2] < -self.p.land_force_N)

    def inside(self, obs: Observation) -> bool:
        return self.height(obs) < self.p.in_height_mm * 1e-3

    def update(self, obs: Observation) -> bool:
        """True once the box has pressed on the rim (grasped, above the rim height) for ``confirm_s``."""
        on = obs.grasped and self.pressing(obs) and self.height(obs) > self.p.rim_height_mm * 1e-3
        if not on:
            self.since, self.window = None, []
            return False
        if self.since is None:
            self.since = obs.t
        self.window.extend(obs.wrench)
        return obs.t - self.since >= self.p.confirm_s - 1e-9

    def cop(self) -> np.ndarray:
        """(x, y) centre of pressure of the landing's samples on the rim's plane, m."""
        w = np.mean(self.window, axis=0) if self.window else self.wrench
        return centre_of_pressure(w[:3], w[3:], self.h_rim)

    def reset(self) -> None:
        self.since, self.window = None, []


class LandingPolicy(CarriedPartPolicy):
    """Base of the policies that act on a landing on the rim (``rim_recovery``, ``search``): the detector,
    the count of landings acted on (``attempts``) and the box going in after one."""

    def reset(self, ctx):
        super().reset(ctx)
        self.det = LandingDetector(self.params, ctx)
        self.state = "watch"
        self.target = np.zeros(6)  # the offset the policy steers toward
        self.attempts = 0  # landings acted on so far
        self.was_in = False

    def watch(self, obs: Observation, count_name: str) -> bool:
        """Feed the detector and, the first time the box is in after an attempt, log an "in" event (the count
        under ``count_name``); True on a landing before the release."""
        landed = self.det.update(obs) and obs.tau < (self.ctx.t_release or np.inf)
        if self.attempts and not self.was_in and obs.grasped and self.det.inside(obs):
            self.was_in = True
            self.event(obs, "in", **{count_name: self.attempts})
        return landed
