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
- encoder noise: white noise on every reading of the joints (the replay's control loop and the
  calibration's poses).

Everything is drawn once from ``seed`` (same robot in every run of a multirun, whichever
calibration method runs, whatever the replay's trials are). The draws keep their order (offsets,
base, then link origins), so adding the link errors did not change a seed's offsets and base.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from pydantic import Field, field_validator

from lfd.geometry import se3_exp
from lfd.registry import Params, register_section


class RobotError(Params):
    """The simulated robot's unknown errors, drawn once with their own seed (same robot in every run)."""

    joint_offset_sigma_deg: float = Field(0.75, ge=0, description="encoder offsets, 1 sigma per joint (0.5-1 deg "
                                          "is what an uncalibrated arm shows)")
    base_pos_sigma_mm: float = Field(2.0, ge=0, description="base placement error, 1 sigma per axis")
    base_rot_sigma_deg: float = Field(0.2, ge=0, description="base orientation error, 1 sigma per axis")
    link_sigma_mm: float = Field(0.3, ge=0, description="link-length errors: each joint origin of the chain moved by "
                                 "this, 1 sigma per axis (simulated robot only; calibration does not fit them)")
    joint_stiffness_Nm_rad: tuple[float, float] = Field(
        (1.0e4, 4.0e3), description="joint stiffness of the large (J1-4) and small (J5-7) actuators, N m/rad; the "
                                    "encoders read link angle + tau/k (assumed: Kinova publishes none); 0 = rigid")
    encoder_noise_deg: float = Field(0.005, ge=0, description="white noise on every joint reading, 1 sigma (assumed)")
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

    def encoders(self, q_link: np.ndarray, tau: np.ndarray, rng: np.random.Generator | None) -> np.ndarray:
        """What the encoders read at link angles ``q_link`` under joint torques ``tau`` (same shape)."""
        q = np.asarray(q_link, float) - self.dq + np.asarray(tau, float) / self.stiffness
        if rng is not None and self.encoder_noise > 0:
            q = q + rng.normal(0.0, self.encoder_noise, q.shape)
        return q


def draw_robot(err: RobotError, T_R_S_nominal: np.ndarray, n_origins: int = 8) -> RobotTruth:
    """The simulated robot drawn from ``err``; ``n_origins`` joint origins in its chain (the Gen3: 7 + flange)."""
    rng = np.random.default_rng(err.seed)
    dq = rng.normal(0.0, np.deg2rad(err.joint_offset_sigma_deg), 7)
    xi = np.concatenate([rng.normal(0.0, err.base_pos_sigma_mm * 1e-3, 3),
                         rng.normal(0.0, np.deg2rad(err.base_rot_sigma_deg), 3)])
    link_dp = rng.normal(0.0, err.link_sigma_mm * 1e-3, (n_origins, 3))
    large, small = err.joint_stiffness_Nm_rad
    k = np.array([large] * 4 + [small] * 3, float)
    k = np.where(k > 0, k, np.inf)
    return RobotTruth(dq, se3_exp(xi) @ np.asarray(T_R_S_nominal, float), link_dp, k,
                      float(np.deg2rad(err.encoder_noise_deg)))


def robot_truth(err: RobotError, T_R_S_nominal: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(dq_true (7,), T_R_S_true) of the simulated robot drawn from ``err`` (see :func:`draw_robot`)."""
    t = draw_robot(err, T_R_S_nominal)
    return t.dq, t.T_R_S
