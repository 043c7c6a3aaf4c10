"""Parameters of the synthetic demonstration world (``demos=synthetic``), validated before simulation.

Lengths in m, forces in N, torques in N*m, times in s, rates in Hz; angles in degrees where the
name says ``_deg``. Variability entries are standard deviations (1 sigma) unless named otherwise.
"""

from __future__ import annotations

from pydantic import Field, model_validator

from lfd.registry import Params

# demos keys of earlier releases that are the task's now (lfd.world.task.TaskBase)
MOVED_TO_TASK = {
    "box_offset": "held_sigma",
    "box_deg": "held_sigma",
    "box_spread": "held_spread",
    "receptacle_spread": "fixed_spread",
}


class SyntheticParams(Params):
    # trials --------------------------------------------------------------------------------------
    n_trials: int = Field(4, ge=1, le=1000, description="number of demonstrations (the paper: 4)")
    duration: float = Field(25.0, ge=8.0, le=600.0, description="length of one trial, s")
    seed: int | None = Field(None, ge=0, description="None: derived from the run's seed")
    output_dir: str | None = Field(
        None, description="folder for the C3D + npz files; None: <cache_dir>/synthetic/<config hash>"
    )
    # recording -----------------------------------------------------------------------------------
    mocap_hz: float = Field(
        125.0,
        gt=0,
        le=1000.0,
        description="marker frame rate; ft_sensor.rate_hz must be a whole multiple of it (a C3D stores "
        "a whole number of analog samples per frame: 125 Hz x 8 = the sensor's 1 kHz)",
    )
    marker_noise: float = Field(0.00015, ge=0, le=0.01, description="marker position noise per axis, m")
    dropout_frac: float = Field(0.02, ge=0, lt=0.5, description="fraction of marker samples lost in occlusion gaps")
    gap_frames: tuple[int, int] = Field((3, 30), description="occlusion gap length range [min, max], frames")
    occluded_markers: list[str] | None = Field(None, description="labels that can be occluded; None: all")
    swap_label: bool = Field(
        False, description="one label swap per trial: two gripper markers exchange labels for a while"
    )
    swap_markers: tuple[str, str] | None = Field(
        None, description="the two labels to swap; None: two random gripper markers"
    )
    swap_frames: tuple[int, int] = Field((20, 60), description="swap duration range, frames")
    # the F/T sensor: section ft_sensor (one model for the demonstrations and the replay)
    # the person ----------------------------------------------------------------------------------
    stiffness: float = Field(300.0, gt=0, description="arm translational stiffness, N/m")
    damping: float = Field(22.0, ge=0, description="N*s/m")
    rot_stiffness: float = Field(8.0, gt=0, description="wrist rotational stiffness, N*m/rad")
    rot_damping: float = Field(0.25, ge=0, description="N*m*s/rad")
    timing_jitter: float = Field(0.03, ge=0, le=0.08, description="relative sigma of each phase's duration")
    via_offset: float = Field(0.0015, ge=0, le=0.01, description="grasp via-point offset on the box, m")
    via_deg: float = Field(1.5, ge=0, le=10, description="grasp yaw / tilt offset, deg")
    carry_offset: float = Field(0.008, ge=0, le=0.05, description="lateral detour of the carry path, m")
    visual_error: float = Field(
        0.0015,
        ge=0,
        le=0.01,
        description="error of the person's visual estimate of the box-to-hole offset, per axis, m "
        "(the person aims with what they see, not the true box pose)",
    )
    visual_deg: float = Field(1.0, ge=0, le=5, description="error of the visual estimate of the box-to-hole yaw, deg")
    vision_error: float = Field(
        0.0015,
        ge=0,
        le=0.02,
        description="error of the person's visual estimate of the box at rest (the pose their "
        "grasp aims at), per axis x, y, z of the box, m; drawn once per "
        "demonstration (docs/concepts.md: the person's perception)",
    )
    vision_deg: float = Field(1.5, ge=0, le=10, description="error of that estimate about the vertical, deg")
    felt_error: float = Field(
        0.001,
        ge=0,
        le=0.02,
        description="error of the person's felt estimate of where the box sits in the hand after "
        "the lift (the carry is planned with it), per axis of the box, m; drawn once "
        "per demonstration",
    )
    felt_deg: float = Field(1.0, ge=0, le=10, description="error of the felt in-hand yaw, deg")
    reaction_delay: tuple[float, float] = Field(
        (0.15, 0.3),
        description="visual reaction time [min, max], s: the "
        "correction starts this long after the look (uniform per trial)",
    )
    aim_bias: tuple[float, float] = Field(
        (0.0, 0.0),
        description="systematic aiming error [x, y] in {R} when "
        "aligning over the hole, m (0: none; for studies of the clearance)",
    )
    haptic_retries: int = Field(
        3,
        ge=0,
        le=10,
        description="how often the person lifts off and tries again after "
        "feeling the box land on the rim (0: they only push)",
    )
    retry_step: float = Field(0.003, ge=0, le=0.02, description="sideways move away from the felt contact per retry, m")
    retry_deg: float = Field(
        1.5, ge=0, le=10, description="turn per retry when the box rests all round (a yaw jam), deg"
    )
    haptic_delay: float = Field(0.1, ge=0, le=1.0, description="reaction time to a felt contact, s")
    aim_bias_deg: float = Field(0.0, ge=-10, le=10, description="systematic yaw aiming error, deg (0: none)")
    tremor: float = Field(0.0001, ge=0, le=0.001, description="tremor RMS per axis at the gripper, m")
    tremor_band: tuple[float, float] = Field((8.0, 12.0), description="tremor frequency band, Hz")
    twist: bool = Field(
        True, description="the task includes a twist about the vertical after seating (false: no phase 'twist' at all)"
    )
    twist_deg: float = Field(6.0, ge=0, le=20, description="twist about the vertical while seated, deg")
    twist_jitter_deg: float = Field(0.5, ge=0, le=5, description="deg")
    push_force: float = Field(2.0, ge=0, le=20, description="downward press while seated, N")
    # pictures ------------------------------------------------------------------------------------
    render: bool = Field(True, description="offscreen render of the scene (skipped with a warning if no GL works)")
    plot: bool = Field(True, description="plot of one trial's markers, finger distance and wrench")

    @model_validator(mode="before")
    @classmethod
    def _moved(cls, data):
        """The keys that moved to the task (it owns its parts, and so their demonstrated spread): one line
        naming the new key."""
        for old, new in MOVED_TO_TASK.items():
            if isinstance(data, dict) and old in data:
                raise ValueError(f"{old} moved to the task: give task.{new}=[m, deg] instead (docs/tasks.md)")
        return data

    @model_validator(mode="after")
    def _consistent(self):
        for name in ("gap_frames", "swap_frames"):
            lo, hi = getattr(self, name)
            if not 1 <= lo <= hi:
                raise ValueError(f"{name}={[lo, hi]}: expected 1 <= min <= max")
        lo, hi = self.reaction_delay
        if not 0 <= lo <= hi <= 1.0:
            raise ValueError(f"reaction_delay={[lo, hi]}: expected 0 <= min <= max <= 1 s")
        lo, hi = self.tremor_band
        if not 0 < lo <= hi:
            raise ValueError(f"tremor_band={[lo, hi]}: expected 0 < low <= high Hz")
        if self.swap_markers is not None and self.swap_markers[0] == self.swap_markers[1]:
            raise ValueError(f"swap_markers={list(self.swap_markers)}: expected two different labels")
        return self
