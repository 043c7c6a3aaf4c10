"""Section ``replay`` (ReplayConfig): how the robot's trials are run and judged.

The robot's own errors are the ``robot_error`` section (``lfd.world.robot_error``).
"""

from __future__ import annotations

from typing import Literal

from pydantic import Field, model_validator

from lfd.registry import Params, register_section
from lfd.summary_keys import renamed_config_key
from lfd.world.scene import CONTACT_TIMECONST


class Displacement(Params):
    """Per-trial displacement of the box's initial pose on the table (in {R})."""

    distribution: Literal["normal", "uniform", "sweep", "demonstrated"] = Field(
        "normal",
        description="normal: sigma = the values below; uniform: +- the values below; sweep: deterministic, "
        "trial i displaces one axis block (x, y, yaw, then all three together) at one of `levels` evenly spaced "
        "values in [-1, 1] x the values below (4 x levels trials cover every block once; more repeat it); "
        "demonstrated: drawn as the synthetic demonstrations draw their held-part starts around task.part_start "
        "(normal with task.held_sigma, plus uniform within task.held_spread; pos_mm and yaw_deg "
        "unused, scale applies; needs demos=synthetic)",
    )
    levels: int = Field(5, ge=2, le=101, description="sweep: values per axis block")
    pos_mm: float = Field(3.0, ge=0, description="x and y displacement scale, mm")
    yaw_deg: float = Field(5.0, ge=0, description="yaw displacement scale, deg")
    scale: float = Field(1.0, ge=0, description="multiplies pos_mm and yaw_deg (0 = no displacement; one sweep knob)")
    seed: int | None = Field(None, description="null = the run's seed (ctx.rng('replay'))")


class Randomise(Params):
    """Per-trial physics draws (off by default), seeded from the trial's seed: each contact geom's
    friction and each contact's softness (the solref time constant) are scaled by a log-normal factor."""

    friction_rel: float = Field(0.0, ge=0, le=1, description="relative sigma of the friction coefficients (0 = off)")
    softness_rel: float = Field(
        0.0,
        ge=0,
        le=1,
        description="relative sigma of the contact time constant (0 = off; never "
        "below two physics steps, the stable minimum)",
    )


def _refuse_renamed(section: str):
    """A before-validator: a key of ``section`` renamed in issue 29 (lfd.summary_keys.CONFIG_RENAMED) is one line
    naming the new key (the Python API's sections; the command checks the whole config in lfd.config)."""

    def check(cls, data):
        if isinstance(data, dict) and (msg := renamed_config_key(data, section)):
            raise ValueError(msg)
        return data

    return model_validator(mode="before")(classmethod(check))


class Situations(Params):
    """New task situations per trial (off by default): the held part's start moved from its nominal start and
    the fixed part moved on the table, observed by the mocap, the reference regenerated for the observed
    frames and PMP re-solved at the robot's fixed base (``lfd.sim.situations``)."""

    enabled: bool = Field(False, description="draw a situation per trial (false: every trial in the nominal one)")
    held_mm: float = Field(
        0.0,
        ge=0,
        le=1000,
        description="held part's start moved this far (x, y) from its nominal start, in a direction drawn per "
        "trial, mm",
    )
    held_yaw_deg: float = Field(
        0.0, ge=0, le=180, description="held part's start turned by this, sign drawn per trial, deg"
    )
    fixed_mm: float = Field(
        0.0,
        ge=0,
        le=1000,
        description="fixed part moved this far on the table (x, y in {W}), in a direction drawn per trial, mm",
    )
    fixed_yaw_deg: float = Field(
        0.0, ge=0, le=180, description="fixed part turned about its vertical by this, sign drawn per trial, deg"
    )
    observe: bool = Field(
        True,
        description="the frames the reference and the base are computed for are the mocap's "
        "estimates (held and fixed parts' markers at rest with noise, one rigid fit each); false = the "
        "true frames",
    )
    observe_displacement: bool = Field(
        False,
        description="the box the mocap sees includes the trial's displacement "
        "(replay.displacement); false = it sees the box at the situation's own start "
        "and the displacement is a perturbation the robot does not know of",
    )
    observe_s: float = Field(0.5, gt=0, le=60, description="how long the mocap sees the frames at rest, s")
    marker_noise: float | None = Field(
        None,
        ge=0,
        le=0.01,
        description="marker noise per axis, m (null: "
        "demos.marker_noise of the synthetic demonstrations; recorded ones: its default)",
    )
    mocap_hz: float | None = Field(
        None,
        gt=0,
        le=1000,
        description="mocap rate, Hz (null: demos.mocap_hz of the synthetic demonstrations; recorded ones: its default)",
    )
    seed: int | None = Field(None, description="null = the run's seed (ctx.rng('replay-situations'))")

    _renamed = _refuse_renamed("replay.situations")  # Situations(**old) too


class ReplayConfig(Params):
    n_trials: int = Field(30, ge=1, le=10000, description="simulated trials (10000: hours of simulation)")
    displacement: Displacement = Displacement()
    situations: Situations = Situations()
    workers: int = Field(0, ge=0, le=256, description="parallel processes; 0 = all cores (1 inside a Hydra joblib job)")
    timestep: float = Field(
        0.001, ge=1e-5, le=0.005, description="control period, s (the Gen3's low-level loop: 1 kHz)"
    )
    physics_substeps: int = Field(
        2,
        ge=1,
        le=20,
        description="physics steps per control period (the command is held "
        "between them); the physics step timestep / physics_substeps must be at most half the "
        "contacts' time constant (lfd.world.scene: 0.5 ms), the demonstrations' step",
    )
    landing_refine: int = Field(
        4,
        ge=1,
        le=8,
        description="after the gripper opens, while the box's fastest point moves "
        "faster than landing_speed, each physics step is split into this many (the contacts "
        "unchanged; a landing sinks by about its speed x the step before they act; 1 = off; "
        "lfd.sim.landing; the python engine only)",
    )
    landing_speed: float = Field(
        0.02,
        ge=0,
        le=10,
        description="box speed (centre + angular x half diagonal) above which landing_refine applies, m/s",
    )
    log_rate_hz: float = Field(
        100.0,
        gt=0,
        le=10000,
        description="rate q, tau, wrench and box pose are logged at (at most the physics "
        "rate); the wrench is the F/T sensor model's output (ft_sensor) box-averaged onto this clock",
    )
    settle_s: float = Field(1.0, ge=0, le=60, description="holding the last reference after the trajectory, s")
    start_s: float = Field(0.3, ge=0, le=60, description="holding the first reference before it starts, s")
    grasp_level: float = Field(
        0.5,
        gt=0,
        lt=1,
        description="the grasp closes when d_ref falls below box width + this "
        "fraction of (open width - box width); 0.5 = half closed: the regression's mean of the "
        "demonstrations' quick closings crosses half way at their median closing time, while a level "
        "near the box width is reached only once the slowest demonstration has closed (late by the "
        "closings' spread plus the regression's smoothing)",
    )
    release_level: float = Field(
        0.6,
        gt=0,
        lt=1,
        description="the grasp opens when d_ref rises above box width + this fraction "
        "of (open width - box width); between the two levels the gripper keeps its state (hysteresis)",
    )
    grip_squeeze: float = Field(
        0.05,
        ge=0,
        description="while grasping the finger target is the box width minus this (not d_ref: "
        "the default closes fully, squeezing with task.gripper.grip_force, as the demonstrator did), m",
    )
    finger_speed: float = Field(
        0.075,
        gt=0,
        le=1,
        description="the most speed of each finger's command, m/s (a Robotiq "
        "2F-85 closes its gap at 20-150 mm/s, i.e. 10-75 mm/s a finger)",
    )
    squeeze_s: float = Field(
        0.15,
        gt=0,
        le=5,
        description="after the pads reach the box the finger target goes on to 'closed' "
        "over this time, so the grip force builds up instead of stepping, s",
    )
    randomise: Randomise = Randomise()
    payload_ramp_s: float = Field(0.3, gt=0, le=10, description="payload compensation fades in/out over this time, s")
    impratio: float = Field(10.0, ge=1)
    engine: Literal["python", "native"] = Field(
        "python",
        description="'python': the controller and the torque filter "
        "run in a 1 kHz Python loop around mj_step1/mj_step2; 'native': the "
        "joint impedance law and the torque limits are MuJoCo actuators and the "
        "trials are stepped in C on replay.workers threads, Python touching them "
        "every chunk_s (lfd.sim.native: what it does not reproduce)",
    )
    chunk_s: float = Field(
        0.01,
        gt=0,
        le=1,
        description="native engine: physics time stepped in C between two Python "
        "calls (the chunk hook's period; rounded to whole steps), s",
    )
    render_frames: int = Field(
        0,
        ge=0,
        le=64,
        description="offscreen frames of trial 0 in one contact sheet (0 = off; needs EGL or OSMesa: MUJOCO_GL=egl)",
    )
    held_nominal: Literal["task", "seat", "grasp"] = Field(
        "task",
        description="undisplaced held-part start: 'task' = task.part_start, where the lab puts it (the point the "
        "demonstrations' starts are spread around); the plan-defined (privileged) scenarios: "
        "'seat' = where the planned path seats it exactly (the planned grasp times the inverse of "
        "the planned release: the demonstrations' in-hand offset kept), 'grasp' = centred under the "
        "planned grasp (where d_ref crosses the grasp level)",
    )
    perception: Literal["blind", "mocap"] = Field(
        "blind",
        description="what the robot perceives of the box: 'blind' = nothing, the plan as fitted; 'mocap' = the "
        "box at rest seen by the mocap at each trial's start (markers with noise, one rigid fit; "
        "needs markers=box), the displacement included, and the reference adapted to it: tpgmm "
        "regenerated for the observed {B0}, any other regressor's grasp moved rigidly by the "
        "observed box's offset from the box its plan grasps (lfd.sim.situations; PMP re-solved "
        "per trial). In replay.situations, 'mocap' makes every regressor follow the observed box "
        "(blind: tpgmm and oracle only)",
    )

    _renamed = _refuse_renamed("replay")

    @model_validator(mode="after")
    def _hysteresis(self):
        if self.release_level < self.grasp_level:
            raise ValueError(f"release_level={self.release_level} must be >= grasp_level={self.grasp_level}")
        dt = self.timestep / self.physics_substeps
        if dt > CONTACT_TIMECONST / 2 * (1 + 1e-9):
            raise ValueError(
                f"timestep / physics_substeps = {dt * 1e3:g} ms: expected <= {CONTACT_TIMECONST / 2 * 1e3:g} "
                "ms, half the contacts' time constant (a coarser step would soften the contacts)"
            )
        return self


register_section("replay", ReplayConfig)
