"""What one replay trial needs and what it returns: ``ReplayPlan`` (picklable: plain configs and arrays,
handed to the workers of ``lfd.sim.pool``) and ``TrialResult``.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
from pydantic import BaseModel

from lfd import registry
from lfd.control.controllers import needs_robot_gains, with_robot_gains
from lfd.kinematics.robot import RobotModel
from lfd.sim.config import ReplayConfig


@dataclass
class ReplayPlan:
    """Everything a worker needs to run trials (picklable: plain configs and arrays)."""

    task: Any  # TaskConfig
    robot: Any  # RobotConfig
    replay: ReplayConfig
    controller: BaseModel  # the validated controller section (a dict is validated once, here); pickles typed
    plugin_dirs: list[str]
    T_W_S_true: np.ndarray  # (4,4) where the simulated robot's base really stands
    dq_true: np.ndarray  # (7,) the robot's real encoder offsets (q_true = q_measured + dq_true)
    dq_est: np.ndarray  # (7,) the controller's estimate (Calibration.dq)
    t: np.ndarray  # (T,) reference clock of q_hat, s
    q_hat: np.ndarray  # (T, 7) true-joint targets (retargeted to the estimated base)
    qd_hat: np.ndarray  # (T, 7)
    d: np.ndarray  # (T,) finger distance reference, m
    box_start: np.ndarray | None = None  # (3,) nominal box start [x, y, yaw] in {R}; None = task.part_start
    ft_sensor: Any = None  # FTSensorConfig (None = the section's defaults)
    seed: int = 0  # trial i draws sensor noise and physics randomisation from default_rng([seed, i])
    truth: Any = None  # RobotTruth: the simulated robot's errors (lfd.world.robot_error); None = the nominal robot
    # (encoder noise of trial i from default_rng([seed, i, 1]))
    adaptation: BaseModel | None = None  # the validated adaptation section (None / name 'none': nothing installed)
    T_R_S_est: np.ndarray | None = None  # (4,4) the base the controller believes in (calibration's estimate)
    demo_wrench: dict | None = None  # the demonstrations' wrench statistics: t (W,), mean (W, 6), cov (W, 6, 6)
    demo_pose: dict | None = None  # the regressor's reference: t (T,), R (T, 3, 3) R_R_G, cov (T, 7, 7) [p, r, d]
    adapt_room_s: float = 0.0  # the part of replay.settle_s that is an adaptation's room for a held clock (extra_s):
    # an adapted trial ends once its clock has run through the plain trial, so it runs only the room it used

    def __setattr__(self, name, value):
        # the sections cross into the workers typed (lfd.registry pickles them by kind and name): a dict is
        # validated here, once, never again in a worker; the robot's nominal gains where the controller
        # leaves them null, per-joint lists checked against the robot (``robot`` is set before ``controller``)
        if name == "controller" and (isinstance(value, dict) or needs_robot_gains(value)):
            raw = value if isinstance(value, dict) else value.model_dump()
            value = registry.validate_section("controller", with_robot_gains(raw, RobotModel(self.robot)))
        elif name == "adaptation" and isinstance(value, dict):
            value = registry.validate_section("adaptation", value)
        object.__setattr__(self, name, value)

    @property
    def n_steps(self) -> int:
        r = self.replay
        return int(round((self.t[-1] - self.t[0] + r.start_s + r.settle_s) / r.timestep))


@dataclass
class TrialResult:
    index: int
    displacement: np.ndarray  # (3,) dx, dy, dyaw
    t: np.ndarray  # (L,) log clock (reference time)
    q: np.ndarray  # (L, 7) true joint angles
    tau: np.ndarray  # (L, 7) commanded torque after the filter
    wrench: np.ndarray  # (L, 6) on {R} in {R}
    box_pose: np.ndarray  # (L, 7) {B} in {R}: x y z qw qx qy qz
    success: bool
    checks: dict
    interventions: int
    filter: dict
    penetration_mm: float  # deepest held-fixed contact
    grip_penetration_mm: float  # deepest pad-held contact (the squeeze)
    wall_s: float
    sim_s: float
    cpu_s: float = 0.0  # this process's CPU time of the control loop (wall_s less what other processes took)
    tau_abs_max: np.ndarray = field(default_factory=lambda: np.zeros(7))  # over every control step
    penetration_by_pair_mm: dict = field(default_factory=dict)  # deepest penetration per pair type (lfd.sim.contacts)
    randomised: dict = field(default_factory=dict)  # the trial's physics draws (scale factors)
    adaptation: dict | None = None  # the online policy's log (lfd.sim.adapter.Adapter.record)
    landing_refined_s: float = 0.0  # trial time run at the finer landing step (lfd.sim.landing)
    contact_steps: dict = field(default_factory=dict)  # physics steps with a contact, per pair type (lfd.sim.contacts)
    controller: dict | None = (
        None  # the controller's own log of the trial (``record()``, e.g. variable_impedance's tank)
    )
