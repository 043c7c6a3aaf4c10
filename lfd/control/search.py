"""``search``: a blind spiral search around the hole, as industrial insertion does (for comparison).

On the same landing detection as ``rim_recovery`` the reference's clock is held and the tool moves on
an Archimedean spiral r = pitch * theta / (2 pi) about where it landed, in the receptacle's plane, at
``speed_mm_s`` along the path, while an admittance on z keeps a light press of ``press_N`` on the
rim. The wrench only says *that* the box sits on the rim, not where the hole is: the spiral tries
every direction while the box presses on the rim (it stands still while the press is lost: over the hole) until it
drops (the tool ``drop_mm`` below where it landed), then the clock runs
on with the lateral offset kept. The spiral ends at ``max_radius_mm`` (the runner's bound of the
correction is 10 mm) or after ``max_time_s``; then the reference runs on.
"""

from __future__ import annotations

import math

import numpy as np
from pydantic import Field

from lfd.control.adaptation import Command, Observation
from lfd.control.landing import LandingParams, LandingPolicy
from lfd.registry import register


class SearchParams(LandingParams):
    pitch_mm: float = Field(
        2.5,
        gt=0,
        le=10,
        description="the spiral's radius grows this much per turn (below the hole's capture of ~4 mm), mm",
    )
    speed_mm_s: float = Field(15.0, gt=0, le=100, description="speed along the spiral, mm/s")
    max_radius_mm: float = Field(9.0, gt=0, le=50, description="the spiral's last radius, mm")
    press_N: float = Field(2.0, gt=0, description="the light press held on the rim while searching, N")
    admittance_mm_per_N_s: float = Field(
        5.0, gt=0, description="z admittance of the press: mm/s of lift per N of excess press"
    )
    drop_mm: float = Field(
        3.0, gt=0, description="the held part has dropped in once the tool is this much below where it landed, mm"
    )
    max_time_s: float = Field(4.5, gt=0, description="longest search, s")
    extra_s: float = Field(
        5.0,
        ge=0,
        le=30,
        description="room for a held clock: a trial runs at most this much "
        "longer than without adaptation (the longest search), s",
    )


@register("adaptation", "search", params=SearchParams)
class Search(LandingPolicy):
    """Hold the clock, spiral in the fixed part's plane under a light press until the held part drops in."""

    def reset(self, ctx):
        super().reset(ctx)

    def _start(self, obs: Observation) -> None:
        self.attempts += 1
        self.centre = obs.offset[:2].copy()
        self.xy = self.centre.copy()
        self.theta = 0.0
        self.t0 = obs.t
        self.z_land = float(obs.T_R_E[2, 3])
        self.z_off = float(obs.offset[2])
        # start the press from where the tool stands (the reference has gone on below it)
        self.z_off = max(self.z_off, float(obs.T_R_E[2, 3] - obs.T_R_E_ref[2, 3]))
        self.state = "search"
        self.event(
            obs,
            "rim",
            search=self.attempts,
            fz_N=round(float(self.det.wrench[2]), 2),
            height_mm=round(self.det.height(obs) * 1e3, 2),
        )
        self.det.reset()

    def _spiral(self) -> np.ndarray:
        p = self.params
        b = p.pitch_mm * 1e-3 / (2 * math.pi)
        r = b * self.theta
        # constant speed along the path: d theta = v dt / sqrt(r^2 + b^2)
        self.theta += p.speed_mm_s * 1e-3 * self.ctx.period_s / math.hypot(r, b)
        r = b * self.theta
        return self.centre + r * np.array([math.cos(self.theta), math.sin(self.theta)])

    def __call__(self, obs: Observation) -> Command:
        p, det = self.params, self.det
        if self.state != "search":
            landed = self.watch(obs, "searches")
            if landed and self.state == "watch":
                self._start(obs)
            else:
                return Command(offset=self.target.copy(), rate=1.0)
        det.pressing(obs)
        fz = float(det.wrench[2])
        if obs.T_R_E[2, 3] < self.z_land - p.drop_mm * 1e-3:  # dropped in: the reference takes it down
            self.state = "watch"
            self.target = obs.offset.copy()
            self.target[2] = 0.0
            self.event(
                obs,
                "dropped",
                after_s=round(obs.t - self.t0, 3),
                offset_mm=[round(float(v) * 1e3, 2) for v in obs.offset[:2]],
            )
            return Command(offset=self.target.copy(), rate=1.0)
        if obs.t - self.t0 > p.max_time_s or np.linalg.norm(obs.offset[:2] - self.centre) > p.max_radius_mm * 1e-3:
            self.state = "gave_up"
            self.target = obs.offset.copy()
            self.target[2] = 0.0
            self.event(obs, "gave_up", after_s=round(obs.t - self.t0, 3))
            return Command(offset=self.target.copy(), rate=1.0)
        # light press: lift while pressing harder than press_N, come down while lighter
        self.z_off += p.admittance_mm_per_N_s * 1e-3 * self.ctx.period_s * (-fz - p.press_N)
        off = obs.offset.copy()
        if -fz > 0.5 * p.press_N:  # on the rim: search on; off it (over the hole?) stand and let it come down
            self.xy = self._spiral()
        off[:2] = self.xy
        off[2] = self.z_off
        return Command(offset=off, rate=0.0)
