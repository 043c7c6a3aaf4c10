"""``rim_recovery``: a box that lands on the rim is lifted, shifted toward the hole and pressed again.

The landing (:mod:`lfd.control.landing`) holds the reference's clock, so the gripper stays closed and
the reference stays where the box met the rim. The centre of pressure of the landing's force says
which rim edge carries the box (the one the box overhangs): the policy lifts the tool ``lift_mm``
above where it stands, moves it away from that edge by ``step_mm`` along each axis of {R} whose
edge carries the box, comes down again and lets the clock run. A second landing on the same edge
steps on by the same amount; one on the opposite edge means the step overshot and comes back half
of it. After ``max_retries`` landings the reference simply runs on.
"""

from __future__ import annotations

import math

import numpy as np
from pydantic import Field

from lfd.control.adaptation import Command, Observation
from lfd.control.landing import LandingParams, LandingPolicy
from lfd.registry import register


class RimRecoveryParams(LandingParams):
    step_mm: float = Field(
        5.0,
        gt=0,
        le=20,
        description="first lateral step away from the loaded rim edge, mm (the "
        "hole captures about clearance + chamfer = 4 mm either way)",
    )
    lift_mm: float = Field(
        3.0, gt=0, le=10, description="lift above where the tool stood at the landing before shifting, mm"
    )
    lower_mm_s: float = Field(20.0, gt=0, description="speed of coming back down onto the reference, mm/s")
    settle_s: float = Field(
        0.1, ge=0, description="pause after the lift and after the shift (the controller catches up), s"
    )
    jam_frac: float = Field(
        0.7,
        gt=0,
        lt=1,
        description="a centre of pressure within this fraction of the hole's half-width "
        "means pressed all round (a yawed part on the chamfer), not on one edge",
    )
    turn_deg: float = Field(3.0, gt=0, le=10, description="first turn about z of a part pressed all round, deg")
    reach_mm: float = Field(10.0, gt=0, le=50, description="the lateral correction at most, mm")
    max_offset_mm: float = Field(
        15.0,
        ge=0,
        le=50,
        description="|translation| of the correction at most, mm: the lateral reach and the lift "
        "above a reference that ran on below the tool (about 5 mm at a landing)",
    )
    max_retries: int = Field(4, ge=0, le=20, description="landings recovered at most; then the reference runs on")


@register("adaptation", "rim_recovery", params=RimRecoveryParams)
class RimRecovery(LandingPolicy):
    """Lift, shift by the step the rim's centre of pressure indicates, press again; bounded retries."""

    def reset(self, ctx):
        super().reset(ctx)
        self.last_step = np.zeros(2)  # the previous lateral step per axis, m
        self.last_turn = 0.0  # the previous turn about z, rad
        self.phase_t = 0.0
        self.h_rim = None  # the tool's height at the first landing (the box on the rim), m: the depth's zero

    def _retry(self, obs: Observation) -> None:
        p, det = self.params, self.det
        cop = det.cop()
        w = np.mean(det.window, axis=0) if det.window else det.wrench
        step, turn = np.zeros(2), 0.0
        if np.abs(cop).max() < p.jam_frac * self.ctx.task.hole_half:
            # pressed all round: a box yawed in the hand rests its corners on the chamfer; the chamfer's
            # push on them turns {R} the way the box is yawed (m_z), so the tool turns back
            away = -np.sign(w[5]) if w[5] else 1.0
            prev = self.last_turn
            turn = away * (math.radians(p.turn_deg) if prev == 0.0 else abs(prev) / (1 if np.sign(prev) == away else 2))
            self.last_turn = turn
        else:
            # the edge the box overhangs carries the press: the axis the centre of pressure is furthest
            # along (along the edge itself it wanders with the box's roll and yaw)
            a = int(np.argmax(np.abs(cop)))
            away = -np.sign(cop[a])
            prev = self.last_step[a]
            # how far down the chamfer the edge sits, from where the first landing stood: the tool's height
            # above the reference's seated height is off by what the reference and the robot's model are
            depth = 0.0 if self.h_rim is None else self.h_rim - det.height(obs)
            if depth > 1e-3:  # the edge sits down the chamfer: the box is off by about what is left of it
                size = max(0.5e-3, self.ctx.task.clearance + self.ctx.task.chamfer - depth)
            elif prev == 0.0:
                size = p.step_mm * 1e-3
            elif np.sign(prev) == away:  # the same edge again: the step was short
                size = abs(prev)
            else:  # the opposite edge: the step overshot
                size = abs(prev) / 2
            step[a] = away * size
            self.last_step[a] = step[a]
        self.attempts += 1
        self.h_rim = det.height(obs) if self.h_rim is None else max(self.h_rim, det.height(obs))
        self.target = obs.offset.copy()
        # lift from where the tool stands (the reference has gone on below it while it pressed)
        z_lag = float(obs.T_R_E[2, 3] - obs.T_R_E_ref[2, 3])
        self.target[2] = max(obs.offset[2], z_lag) + p.lift_mm * 1e-3
        # the runner bounds |offset|: the lateral target keeps within what the lift leaves
        xy = self.target[:2] + step
        room = min(p.reach_mm * 1e-3, math.sqrt(max(0.0, (p.max_offset_mm * 1e-3) ** 2 - self.target[2] ** 2)) - 1e-6)
        n = float(np.linalg.norm(xy))
        self.target[:2] = xy if n <= room else xy * room / n
        turn = (
            float(np.clip(self.target[5] + turn, -math.radians(p.max_offset_deg), math.radians(p.max_offset_deg)))
            - self.target[5]
        )
        self.target[5] += turn
        self.lift_to = float(obs.T_R_E[2, 3]) + 0.7 * p.lift_mm * 1e-3
        self.event(
            obs,
            "rim",
            retry=self.attempts,
            cop_mm=[round(float(c) * 1e3, 2) for c in cop],
            fz_N=round(float(det.wrench[2]), 2),
            step_mm=[round(float(s) * 1e3, 2) for s in step],
            turn_deg=round(math.degrees(turn), 2),
            mz_Nm=round(float(w[5]), 4),
            height_mm=round(det.height(obs) * 1e3, 2),
            lag_mm=round(z_lag * 1e3, 2),
            target_mm=[round(float(v) * 1e3, 2) for v in self.target[:3]],
        )
        self.state, self.phase_t = "lift", obs.t
        det.reset()

    def __call__(self, obs: Observation) -> Command:
        p, det = self.params, self.det
        if self.state in ("watch", "press", "gave_up"):
            landed = self.watch(obs, "retries")
            if landed and self.state != "gave_up":
                if self.attempts >= p.max_retries:
                    self.state = "gave_up"
                    self.event(obs, "gave_up", retries=self.attempts)
                else:
                    self._retry(obs)
                    return Command(offset=self._lifting(obs), rate=0.0)
            return Command(offset=self.target.copy(), rate=1.0)
        if self.state == "lift":
            off = self._lifting(obs)
            if obs.T_R_E[2, 3] >= self.lift_to or obs.t - self.phase_t > 0.5:
                if obs.t - self.phase_t >= p.settle_s:
                    self.state, self.phase_t = "shift", obs.t
            return Command(offset=off, rate=0.0)
        if self.state == "shift":
            off = obs.offset.copy()
            off[:2] = self.target[:2]
            off[3:] = self.target[3:]
            moved = (
                np.linalg.norm(obs.offset[:2] - self.target[:2]) < 1e-5 and abs(obs.offset[5] - self.target[5]) < 1e-5
            )
            if (moved and obs.t - self.phase_t >= p.settle_s) or obs.t - self.phase_t > 0.5:
                self.state, self.phase_t = "lower", obs.t
            return Command(offset=off, rate=0.0)
        # lower: back onto the held reference, then let it run
        off = obs.offset.copy()
        off[2] = max(0.0, off[2] - p.lower_mm_s * 1e-3 * self.ctx.period_s)
        self.target[2] = off[2]
        if off[2] <= 0.0:
            self.state = "press"
            self.target = off.copy()
            return Command(offset=off, rate=1.0)
        # a landing while coming down (the rim again): retried at once from here
        if det.update(obs) and self.attempts < p.max_retries:
            self._retry(obs)
            return Command(offset=self._lifting(obs), rate=0.0)
        return Command(offset=off, rate=0.0)

    def _lifting(self, obs: Observation) -> np.ndarray:
        off = obs.offset.copy()
        off[2] = self.target[2]
        return off
