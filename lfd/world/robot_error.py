"""Section ``robot_error``: the simulated robot's true, unknown errors.

Calibration (``lfd.calibration``) fits joint offsets and the base pose. The simulated robot has
more than that, so that a calibration is judged on a robot it cannot model exactly:

- joint offsets dq_true (its encoders read q_true - dq_true) and a base placement error
  (T_R_S_true = exp(xi) T_R_S_nominal): what the calibration fits;
- link-length errors: every joint origin of the kinematic chain (the URDF's ``<origin xyz>``)
  moved by a few tenths of a millimetre; only the simulated robot has them (``lfd.sim.robot``),
  the controller's and the planner's model stay nominal;
- joint elasticity: the encoder sits on the motor side of a joint of stiffness k, so under a
  load torque tau it reads the link angle + tau / k (Kinova publishes no joint stiffness: the
  values are assumed, of the order of a harmonic drive plus a joint torque sensor);
- encoder noise and quantisation: white noise on every reading of the joints (the replay's control
  loop and the calibration's poses), then rounded to the encoder's resolution;
- what a nominal dynamic model gets wrong (the replay's controller compensates gravity with its own
  nominal model, ``lfd.sim.own_model``): each robot body's mass scaled and its centre of mass moved
  (arm links and the gripper's bodies), the held box's mass off by up to +-``payload_mass_rel``,
  and each joint's Coulomb friction and viscous damping scaled (log-normal) from the robot section's
  nominal values;
- the actuators: the applied torque is the command delayed by ``torque_delay_s`` through a first-order
  lag of ``torque_bandwidth_hz`` (the Gen3's low-level loop: 1 kHz command, current loop behind it).

Everything is drawn once from ``seed`` (same robot in every run of a multirun, whichever
calibration method runs, whatever the replay's trials are). The draws keep their order (offsets,
base, then link origins), so adding the link errors did not change a seed's offsets and base; the
dynamic errors come from a second stream of the same seed, so they did not change those either.
Where each value comes from: docs/concepts.md, "The simulated robot".
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from pydantic import Field, field_validator

from lfd.geometry import se3_exp
from lfd.registry import Params, register_section

NO_LAG_HZ = 1e5  # an actuator bandwidth at or above this is no lag (the config's upper bound)

# the dynamic errors a controller with a nominal model cannot know, all off: a robot whose dynamics are its
# model's (``RobotError(**IDEAL_DYNAMICS)``; what the native engine can run, tests of exact physics)
IDEAL_DYNAMICS = {
    "encoder_noise_deg": 0.0,
    "encoder_resolution_deg": 0.0,
    "joint_stiffness_Nm_rad": (0.0, 0.0),
    "mass_rel": 0.0,
    "com_mm": 0.0,
    "payload_mass_rel": 0.0,
    "torque_delay_s": 0.0,
    "torque_bandwidth_hz": NO_LAG_HZ,
}


class RobotError(Params):
    """The simulated robot's unknown errors, drawn once with their own seed (same robot in every run)."""

    joint_offset_sigma_deg: float = Field(
        0.75, ge=0, description="encoder offsets, 1 sigma per joint (0.5-1 deg is what an uncalibrated arm shows)"
    )
    base_pos_sigma_mm: float = Field(2.0, ge=0, description="base placement error, 1 sigma per axis")
    base_rot_sigma_deg: float = Field(0.2, ge=0, description="base orientation error, 1 sigma per axis")
    link_sigma_mm: float = Field(
        0.3,
        ge=0,
        description="link-length errors: each joint origin of the chain moved by "
        "this, 1 sigma per axis (simulated robot only; calibration does not fit them)",
    )
    joint_stiffness_Nm_rad: tuple[float, float] = Field(
        (1.0e4, 4.0e3),
        description="joint stiffness of the large (J1-4) and small (J5-7) actuators, N m/rad; the "
        "encoders read link angle + tau/k (assumed: Kinova publishes none); 0 = rigid",
    )
    encoder_noise_deg: float = Field(0.005, ge=0, description="white noise on every joint reading, 1 sigma (assumed)")
    encoder_resolution_deg: float = Field(
        0.001, ge=0, le=1, description="the encoders' quantisation step, deg (0 = continuous)"
    )
    mass_rel: float = Field(
        0.05,
        ge=0,
        le=0.5,
        description="each robot body's mass scaled by 1 + this x N(0, 1) "
        "(arm links and gripper bodies; inertia scaled with it)",
    )
    com_mm: float = Field(
        5.0, ge=0, le=50, description="each robot body's centre of mass moved by this, 1 sigma per axis, mm"
    )
    payload_mass_rel: float = Field(
        0.2,
        ge=0,
        le=0.9,
        description="the box's true mass is the task's x (1 + U(-this, this)); the controller compensates the task's",
    )
    friction_rel: float = Field(
        0.3,
        ge=0,
        le=2,
        description="each joint's Coulomb friction and viscous damping scaled "
        "by exp(this x N(0, 1)) from robot.frictionloss / robot.damping",
    )
    torque_delay_s: float = Field(
        0.001,
        ge=0,
        le=0.05,
        description="the applied torque is the command of this long ago (whole control periods), s",
    )
    torque_bandwidth_hz: float = Field(
        500.0, gt=0, le=NO_LAG_HZ, description="first-order lag of the applied torque behind the delayed command, Hz"
    )
    seed: int = Field(7, ge=0)

    @field_validator("joint_stiffness_Nm_rad")
    @classmethod
    def _stiffness(cls, v):
        if min(v) < 0:
            raise ValueError(f"joint stiffness {v}: expected values >= 0 (0 = rigid)")
        return v


register_section("robot_error", RobotError)


@dataclass
class RobotTruth:
    """One drawn robot: what the simulation knows and the controller does not."""

    dq: np.ndarray  # (7,) rad, q_true = q_measured + dq (without load and noise)
    T_R_S: np.ndarray  # (4, 4) the true base in {R}
    link_dp: np.ndarray  # (n_origins, 3) m, added to each joint origin of the chain, in its parent link
    stiffness: np.ndarray  # (7,) N m/rad; inf = rigid
    encoder_noise: float  # rad, 1 sigma per reading
    encoder_resolution: float = 0.0  # rad, quantisation step (0 = continuous)
    mass_scale: np.ndarray | None = None  # (N_BODIES,) robot bodies' mass factors, in lfd.sim.robot's body order
    com_dp: np.ndarray | None = None  # (N_BODIES, 3) m, moves each robot body's centre of mass (body frame)
    payload_scale: float = 1.0  # the box's true mass / the task's
    friction_scale: np.ndarray | None = None  # (7,) factors on each joint's Coulomb friction
    damping_scale: np.ndarray | None = None  # (7,) factors on each joint's viscous damping
    torque_delay_s: float = 0.0  # the applied torque lags the command by this (whole control periods)
    torque_bandwidth_hz: float = float("inf")  # first-order lag behind the delayed command (inf = none)

    def quantise(self, q: np.ndarray, out: np.ndarray | None = None) -> np.ndarray:
        """Readings rounded to the encoder's resolution (into ``out`` when given: the control loop's in-place
        reading; ``out`` may be ``q``)."""
        r = self.encoder_resolution
        if r <= 0:
            if out is not None and out is not q:
                out[:] = q
            return q if out is None else out
        out = np.divide(q, r, out=out)
        np.round(out, out=out)
        out *= r
        return out

    def encoders(self, q_link: np.ndarray, tau: np.ndarray, rng: np.random.Generator | None) -> np.ndarray:
        """What the encoders read at link angles ``q_link`` under joint torques ``tau`` (same shape)."""
        q = np.asarray(q_link, float) - self.dq + np.asarray(tau, float) / self.stiffness
        if rng is not None and self.encoder_noise > 0:
            q = q + rng.normal(0.0, self.encoder_noise, q.shape)
        return self.quantise(q)


N_BODIES = 32  # inertial errors drawn for this many robot bodies (any arm of the project fits), used in order


def large_actuators(tau_max) -> np.ndarray:
    """Which joints have the large actuators: torque limit at least half the arm's largest (the Gen3's J1-4)."""
    tau_max = np.asarray(tau_max, float)
    return tau_max >= 0.5 * tau_max.max()


def joint_stiffness(err: RobotError, large) -> np.ndarray:
    """(n,) joint stiffness, N m/rad: ``joint_stiffness_Nm_rad``'s first value on the large actuators, its
    second on the others; inf where 0 (a rigid joint)."""
    k = np.where(np.asarray(large, bool), *err.joint_stiffness_Nm_rad).astype(float)
    return np.where(k > 0, k, np.inf)


def draw_robot(
    err: RobotError, T_R_S_nominal: np.ndarray, n_origins: int = 8, large=(True,) * 4 + (False,) * 3
) -> RobotTruth:
    """The simulated robot drawn from ``err``; ``n_origins`` joint origins in its chain (7 joints + flange
    by default); ``large`` (n,): which joints have the large actuators (``joint_stiffness_Nm_rad``'s first
    value), one per joint."""
    large = np.asarray(large, bool)
    n = len(large)
    rng = np.random.default_rng(err.seed)
    dq = rng.normal(0.0, np.deg2rad(err.joint_offset_sigma_deg), n)
    xi = np.concatenate(
        [rng.normal(0.0, err.base_pos_sigma_mm * 1e-3, 3), rng.normal(0.0, np.deg2rad(err.base_rot_sigma_deg), 3)]
    )
    link_dp = rng.normal(0.0, err.link_sigma_mm * 1e-3, (n_origins, 3))
    k = joint_stiffness(err, large)
    dyn = np.random.default_rng([err.seed, 1])  # a second stream: the kinematic draws above stay as they were
    mass_scale = np.clip(1.0 + err.mass_rel * dyn.standard_normal(N_BODIES), 0.5, 1.5)
    com_dp = dyn.normal(0.0, err.com_mm * 1e-3, (N_BODIES, 3))
    payload = 1.0 + dyn.uniform(-err.payload_mass_rel, err.payload_mass_rel)
    fric = np.exp(err.friction_rel * dyn.standard_normal((2, n)))
    return RobotTruth(
        dq,
        se3_exp(xi) @ np.asarray(T_R_S_nominal, float),
        link_dp,
        k,
        float(np.deg2rad(err.encoder_noise_deg)),
        float(np.deg2rad(err.encoder_resolution_deg)),
        mass_scale,
        com_dp,
        float(payload),
        fric[0],
        fric[1],
        float(err.torque_delay_s),
        float(err.torque_bandwidth_hz),
    )


def robot_truth(err: RobotError, T_R_S_nominal: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(dq_true (7,), T_R_S_true) of the simulated robot drawn from ``err`` (see :func:`draw_robot`)."""
    t = draw_robot(err, T_R_S_nominal)
    return t.dq, t.T_R_S
