"""``wrench_servo``: an admittance law that drives the sensed wrench toward the demonstrations'.

At every call the policy compares the mean of the F/T samples that arrived with the demonstrations'
wrench at the same phase (the reference clock tau), ``e = w - mean(tau)``, and measures it in the
demonstrations' own spread: the Mahalanobis distance ``d = sqrt(e' S^-1 e)`` with ``S = cov(tau)`` plus
a floor (the sensor's noise; the demonstrations barely vary in free air). Inside the dead band
(``d <= dead_band``) it does nothing; beyond, it acts on the excess only, ``x = e (1 - dead_band / d)``,
and moves the tool (velocities in {R}, integrated into the runner's offset):

- laterally, above the hole, against the moment error about the rim's centre (0, 0, wall_height) of
  {R}: a box that bears on one side of the hole presses the rim at ``y`` with ``F_z < 0`` and so shows
  ``M'_x = M_x + h F_y = y F_z`` (``M'_y = M_y - h F_x = -x F_z``), whatever friction the rim adds in
  its plane while the box slides: ``v_y = +k_m x[M'x]``, ``v_x = -k_m x[M'y]`` move the tool toward
  the hole's centre;
- laterally, once the tool is ``inside_depth_mm`` below the chamfer's foot (``wall_height - chamfer``
  above the reference's seated height, 12 mm above it for the default task; at least half way down
  from the foot): the box inside the hole's walls, which fix where it is to the clearance; along the
  force excess:
  ``v_xy = -k_w x[F_xy]``. A box pushed against a wall at height ``z_c`` below the rim shows
  ``M'_x = (h - z_c) F_y``, of the sign of the push, so the rim's law would move the tool further into
  that wall; the wall's own force says which way to give;
- vertically so that the press follows the demonstrated ``F_z``: ``v_z = -k_f x[Fz]`` (pressing harder
  than the demonstrations lifts, a lighter press than theirs pushes down), within ``max_lift_mm`` /
  ``max_press_mm`` so that the vertical part never eats the lateral part's share of the runner's bound;
- about z against the twist error: ``w_z = -k_r x[Mz]``.

While the box presses harder than the demonstrations by more than ``hold_press_N`` (beyond the dead
band) the reference's clock slows to a hold, so the release never comes while the box is on the rim;
the hold is bounded by the room the trial has (``extra_s``). The policy acts only while the gripper
holds the box; its corrections are logged as events (first excess, each hold).
"""

from __future__ import annotations

import numpy as np
from pydantic import Field

from lfd.control.adaptation import AdaptationParams, CarriedPartPolicy, Command, nearest_index, seated_height
from lfd.registry import register


class WrenchServoParams(AdaptationParams):
    """The admittance's gains, dead band and hold; the runner's bounds come from AdaptationParams."""

    gain_moment: float = Field(600.0, ge=0, description="lateral tool speed per N*m of moment excess, mm/s/(N*m)")
    gain_force: float = Field(3.0, ge=0, description="vertical tool speed per N of F_z excess, mm/s/N")
    gain_wall: float = Field(
        4.0,
        ge=0,
        description="lateral tool speed per N of lateral force excess once the held part is inside the hole, mm/s/N",
    )
    inside_depth_mm: float = Field(
        10.0,
        ge=0,
        description="the held part is inside the hole's walls once the tool is this much "
        "below the chamfer's foot (the wall's height less the chamfer "
        "above the reference's seated height; at least half way down "
        "from there), mm",
    )
    gain_twist: float = Field(30.0, ge=0, description="rotation speed about z per N*m of M_z excess, deg/s/(N*m)")
    dead_band: float = Field(
        2.0, ge=0, description="Mahalanobis distance from the demonstrations' wrench ignored, sigma"
    )
    floor_force_N: float = Field(
        0.1, gt=0, description="standard deviation floor of each force axis (sensor noise, drift), N"
    )
    floor_torque_Nm: float = Field(0.005, gt=0, description="standard deviation floor of each torque axis, N*m")
    max_lift_mm: float = Field(
        3.0,
        ge=0,
        description="the vertical correction lifts the tool at most this much (the rest "
        "of max_offset_mm stays for the lateral one), mm",
    )
    max_press_mm: float = Field(
        3.0, ge=0, description="the vertical correction pushes the tool down at most this much, mm"
    )
    hold_press_N: float = Field(
        2.0,
        gt=0,
        description="the reference's clock stops once the held part presses this much "
        "harder than the demonstrations (beyond the dead band), N",
    )
    max_offset_mm: float = Field(
        15.0,
        ge=0,
        le=50,
        description="|translation| of the correction at most (the in-hand "
        "offsets of a 6 mm displacement reach 10 mm), mm",
    )
    hold_margin_s: float = Field(
        0.5, ge=0, description="the clock runs again once the trial's extra room is this close to spent, s"
    )

    def composition_error(self, cfg) -> str | None:
        """A twist law needs a part whose turn about the vertical the walls resist (lfd.config.validate)."""
        if self.gain_twist > 0 and not cfg.task.twist_ok:
            return (
                f"gain_twist={self.gain_twist:g}: turning the part against M_z cannot work for task "
                f"{cfg.task.name} (a round part: its M_z is friction only); set adaptation.gain_twist=0"
            )
        return None


@register("adaptation", "wrench_servo", params=WrenchServoParams)
class WrenchServo(CarriedPartPolicy):
    """Admittance toward the demonstrations' phase-aligned wrench statistics (see the module doc)."""

    def reset(self, ctx) -> None:
        super().reset(ctx)
        p = self.params
        self.S_inv = None
        if ctx.wrench_mean is not None:
            floor = np.r_[np.full(3, p.floor_force_N**2), np.full(3, p.floor_torque_Nm**2)]
            cov = (
                np.zeros((len(ctx.wrench_t), 6, 6))
                if ctx.wrench_cov is None
                else np.nan_to_num(np.asarray(ctx.wrench_cov, float))
            )
            self.S_inv = np.linalg.inv(cov + np.diag(floor))
            self.mean = np.nan_to_num(np.asarray(ctx.wrench_mean, float))
            self.wt = np.asarray(ctx.wrench_t, float)
        self.k = np.array([p.gain_moment, p.gain_force, np.deg2rad(p.gain_twist)])
        self.h = float(ctx.task.depth)
        foot = self.h - float(ctx.task.chamfer)  # the chamfer's foot above the floor
        self.z_inside = seated_height(ctx) + max(foot - 1e-3 * p.inside_depth_mm, 0.5 * foot)
        self.excess_seen = False
        self.holding = False

    def __call__(self, obs) -> Command:
        off = obs.offset.copy()
        if self.S_inv is None or not obs.grasped or not len(obs.wrench):
            self.state = "idle" if obs.grasped or not self.excess_seen else "released"
            return Command(offset=off)
        p, dt = self.params, self.ctx.period_s
        i = nearest_index(self.wt, obs.tau)
        e = obs.wrench.mean(axis=0) - self.mean[i]
        d = float(np.sqrt(max(e @ self.S_inv[i] @ e, 0.0)))
        if d <= p.dead_band:
            self.state = "matched"
            self.holding = False
            return Command(offset=off)
        x = e * (1.0 - p.dead_band / d)
        mx, my = x[3] + self.h * x[1], x[4] - self.h * x[0]  # about the rim's centre
        if not self.excess_seen:
            self.excess_seen = True
            self.event(obs, "excess", sigma=round(d, 2), wrench_error=np.round(e, 3).tolist())
        km, kf, kr = self.k
        if obs.T_R_E[2, 3] < self.z_inside:  # inside the walls: give way to their push
            v = 1e-3 * np.array([-p.gain_wall * x[0], -p.gain_wall * x[1], -kf * x[2]])  # m/s in {R}
        else:
            v = 1e-3 * np.array([-km * my, km * mx, -kf * x[2]])
        off[:3] += v * dt
        off[2] = min(max(off[2], -1e-3 * p.max_press_mm), 1e-3 * p.max_lift_mm)
        off[5] += -kr * x[5] * dt
        press = max(0.0, -x[2])
        room = obs.t - obs.tau < p.extra_s - p.hold_margin_s
        rate = float(np.clip(1.0 - press / p.hold_press_N, 0.0, 1.0)) if room else 1.0
        if rate < 1.0 and not self.holding:  # one event per slowdown, from the clock at full rate
            self.holding = True
            self.event(obs, "hold", press_N=round(press, 2), offset_mm=np.round(off[:3] * 1e3, 2).tolist())
        elif rate == 1.0:
            self.holding = False
        self.state = "holding" if rate < 1.0 else "servoing"
        return Command(offset=off, rate=rate)
