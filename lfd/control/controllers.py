"""Replay controllers (registry kind ``controller``).

Both compute a desired joint torque from the controller's own view of the robot, a
:class:`ControlState` filled in place by the runner each control step:

- ``q``    measured joint angles (encoders: the true angle minus the unknown offset), rad
- ``qd``   joint velocities estimated from the encoders (``lfd.control.estimation``), rad/s
- ``bias`` gravity + Coriolis torque of arm and gripper from the controller's own nominal model, N*m
- ``tau_payload``  J^T m g of the held part, its nominal mass (zero when nothing is held), N*m
- ``tool()``  the controller model's tool pose T_S_E (4,4) and Jacobian (6,7) [linear; angular]
  in {S}, evaluated at ``q + dq_est`` (only for controllers with ``needs_tool = True``)

and a :class:`ControlReference` (targets on the control clock) built once per trial.
The runner always passes the result through :class:`lfd.control.TorqueLimitFilter`.

``joint_impedance``:   tau = K (q_t - q) - D (qd - ff * qd_t) + bias + tau_payload,
                       q_t = q_hat - dq_est (the measured-joint value that puts the true joint at
                       q_hat; Calibration.dq is q_true - q_measured), ff = velocity_feedforward.
``cartesian_impedance``: tau = J^T [Kp e_p - Dp v; Kr e_r - Dr w] + N (Kn (q_t - q) - Dn qd)
                       + bias + tau_payload, with e_r = log(R_t R^T) in {S} and N the
                       (dynamically inconsistent) null-space projector I - J^T (J J^T)^-1 J,
                       its inverse refreshed every 10 control steps.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from pydantic import Field, field_validator

from lfd.control import velocity_loop
from lfd.control.gain_bounds import ROBOT_GAINS, gain_bound_error, tool_gain_error
from lfd.errors import ConfigError, LfdError
from lfd.registry import Params, build, register, validate_section


class ControllerParams(Params):
    """What every controller shares: the payload compensation and the torque safety filter's limits."""

    payload_compensation: bool = Field(True, description="add J^T m g of the held part")
    torque_rate_limit: float = Field(2000.0, gt=0, description="safety filter rate limit, N*m/s per joint")
    velocity_filter_hz: float = Field(
        25.0,
        gt=0,
        le=500,
        description="cutoff of the first-order low-pass on the "
        "encoders' backward difference that gives the joint velocities, Hz "
        "(lfd.control.estimation)",
    )
    effort_limits: list[float] | None = Field(
        None, description="safety filter limits per joint, N*m; null = the robot's torque limits (robot.tau_max)"
    )

    @field_validator("effort_limits")
    @classmethod
    def _positive(cls, v):
        if v is not None and (not v or any(x <= 0 for x in v)):
            raise ValueError(f"expected one positive value per joint (N*m), got {v}")
        return v

    def composition_error(self, cfg) -> str | None:
        """Gains the configured robot cannot apply (``lfd.control.gain_bounds``; lfd.config.validate): the
        per-joint ones, and a Cartesian controller's tool-point ones (``tool_gains``). A robot that does not
        build is left to the robot's own check, which names its file."""
        try:
            robot = build("robot", cfg.robot)
        except LfdError:
            return None
        return (
            gain_bound_error(self.model_dump(), robot)
            or tool_gain_error(self.tool_gains(), robot)
            or velocity_loop.loop_error(cfg, robot)
        )

    def tool_gains(self) -> dict[str, tuple[str, str, float]]:
        """A Cartesian controller's tool-point gains: key -> ("pos"/"rot", "stiffness"/"damping", value)."""
        return {}


def _seven(name: str):
    """Per-joint values: non-negative (their count is checked against the robot: ``with_robot_gains``)."""

    def check(cls, v):
        if v is not None and (not v or any(x < 0 for x in v)):
            raise ValueError(f"{name}: expected non-negative values, one per joint, got {v}")
        return v

    return field_validator(name)(classmethod(check))


def _spread(name: str):
    """One number means the same value for every joint (``controller.stiffness=200``)."""

    def spread(cls, v):
        return [v] if isinstance(v, (int, float)) and not isinstance(v, bool) else v

    return field_validator(name, mode="before")(classmethod(spread))


PER_JOINT = ("stiffness", "damping", "null_stiffness", "null_damping", "effort_limits")


def needs_robot_gains(section) -> bool:
    """Whether a validated controller section still has a null gain or a one-value per-joint list
    (``with_robot_gains`` fills and spreads them)."""
    vals = [getattr(section, k, None) for k in PER_JOINT]
    return any(getattr(section, k, 0) is None for k in ROBOT_GAINS) or any(
        isinstance(v, (list, tuple)) and len(v) == 1 for v in vals
    )


def with_robot_gains(controller: dict, robot) -> dict:
    """A controller section (dict) with the robot's nominal gains where it leaves them null and every
    per-joint list of the robot's length (one value: the same on every joint); ``robot``: a ``RobotModel``.
    A section with a ``name`` is validated first (its model's defaults filled in)."""
    out = dict(controller)
    if "name" in out:
        out = validate_section("controller", out).model_dump()
    for key in PER_JOINT:
        if key not in out:
            continue
        v = out[key]
        if v is not None and not isinstance(v, (list, tuple)):
            continue  # a plugin's own scalar of that name (e.g. one gain for every joint): its meaning, not ours
        if v is None and key in ROBOT_GAINS:
            v = getattr(robot, ROBOT_GAINS[key]).tolist()
        if v is not None and len(v) == 1:
            v = list(v) * robot.n
        if v is not None and len(v) != robot.n:
            raise ConfigError(
                f"config error: controller.{key}={list(v)}: {len(v)} values; the robot "
                f"({robot.cfg.name}) has {robot.n} joints ({', '.join(robot.joint_names)})"
            )
        out[key] = v
    if msg := gain_bound_error(out, robot):
        raise ConfigError(f"config error: controller: {msg}")
    return out


@dataclass
class ControlReference:
    """Targets on the control clock (n steps of dt)."""

    dt: float
    q_t: np.ndarray  # (n, 7) measured-joint targets (q_hat - dq_est)
    qd_t: np.ndarray  # (n, 7)
    T_S_E: np.ndarray | None = None  # (n, 4, 4) tool targets in {S} (controller model FK of q_hat)
    demo: object | None = None  # the demonstrations' statistics on the control clock (for ``needs_demo``
    # controllers: lfd.control.schedule.DemoSchedule)


class ControlState:
    """The controller's view of the robot; the runner overwrites the arrays in place."""

    __slots__ = ("q", "qd", "bias", "tau_payload", "tool")

    def __init__(self, n: int = 7, tool: Callable[[], tuple[np.ndarray, np.ndarray]] | None = None):
        self.q = np.zeros(n)
        self.qd = np.zeros(n)
        self.bias = np.zeros(n)
        self.tau_payload = np.zeros(n)
        self.tool = tool


class JointImpedanceParams(ControllerParams):
    """``controller=joint_impedance``: tau = K (q_ref - q) - D (qd - ff qd_ref) + bias + payload."""

    stiffness: list[float] | None = Field(
        None, description="K per joint (null = the robot's nominal gains, robot.stiffness), N*m/rad"
    )
    damping: list[float] | None = Field(
        None, description="D per joint (null = the robot's nominal gains, robot.impedance_damping), N*m*s/rad"
    )
    velocity_feedforward: bool = Field(False, description="damp towards the reference velocity instead of zero")
    _k = _seven("stiffness")
    _d = _seven("damping")
    _k1 = _spread("stiffness")
    _d1 = _spread("damping")


@register("controller", "joint_impedance", params=JointImpedanceParams)
class JointImpedance:
    """The paper's joint impedance law on the measured joints (the controller's own model only)."""

    needs_tool = False

    def __init__(self, params: JointImpedanceParams):
        self.params = params
        self.K = np.asarray(params.stiffness, float)
        self.D = np.asarray(params.damping, float)
        self.ff = 1.0 if params.velocity_feedforward else 0.0
        self.ref: ControlReference | None = None

    def reset(self, ref: ControlReference) -> None:
        """Before each trial: the joint targets q_t, qd_t over the control steps."""
        self.ref = ref

    def __call__(self, k: int, s: ControlState) -> np.ndarray:
        """Joint torques (7,) N m at control step k."""
        # the targets are read at every step: an online adaptation rewrites them ahead of the controller
        return self.K * (self.ref.q_t[k] - s.q) - self.D * (s.qd - self.ref.qd_t[k] * self.ff) + s.bias + s.tau_payload


class CartesianImpedanceParams(ControllerParams):
    """``controller=cartesian_impedance``: a spring-damper at the tool point, a joint posture in its null space."""

    pos_stiffness: float = Field(3000.0, ge=0, description="N/m at the tool point")
    rot_stiffness: float = Field(60.0, ge=0, description="N*m/rad")
    pos_damping: float = Field(
        35.0,
        ge=0,
        description="N*s/m (at most what the encoders' velocity estimate carries: lfd.control.velocity_loop; "
        "80 chattered on every arm)",
    )
    rot_damping: float = Field(2.0, ge=0, description="N*m*s/rad")
    null_stiffness: list[float] = Field(
        [10.0], description="null-space pull to q_hat, N*m/rad (one value: every joint)"
    )
    null_damping: list[float] | None = Field(
        None, description="null-space damping, N*m*s/rad (null = the robot's nominal, robot.null_damping)"
    )
    _k = _seven("null_stiffness")
    _d = _seven("null_damping")
    _k1 = _spread("null_stiffness")
    _d1 = _spread("null_damping")

    def tool_gains(self):
        return {f"{a}_{k}": (a, k, getattr(self, f"{a}_{k}")) for a in ("pos", "rot") for k in ("stiffness", "damping")}


@register("controller", "cartesian_impedance", params=CartesianImpedanceParams)
class CartesianImpedance:
    """Cartesian impedance at the tool point in {S}, mapped through J^T, with a null-space posture term."""

    needs_tool = True

    def __init__(self, params: CartesianImpedanceParams):
        self.params = params
        p = params
        self.Kx = np.array([p.pos_stiffness] * 3 + [p.rot_stiffness] * 3)
        self.Dx = np.array([p.pos_damping] * 3 + [p.rot_damping] * 3)
        self.null = NullSpace(p.null_stiffness, p.null_damping)
        self.ref: ControlReference | None = None

    def reset(self, ref: ControlReference) -> None:
        """Before each trial: the tool targets T_S_E over the control steps (and the joint ones for the posture)."""
        if ref.T_S_E is None:
            raise ValueError("cartesian_impedance needs ControlReference.T_S_E (tool targets in {S})")
        self.ref = ref
        self.null.reset()

    def wrench(self, T_t, T, J, qd) -> np.ndarray:
        """Task-space force [f; m] in {S} from the pose error and the tool twist J qd."""
        e = np.empty(6)
        e[:3] = T_t[:3, 3] - T[:3, 3]
        e[3:] = _rotvec(T_t[:3, :3] @ T[:3, :3].T)
        return self.Kx * e - self.Dx * (J @ qd)

    def __call__(self, k: int, s: ControlState) -> np.ndarray:
        """Joint torques (7,) N m at control step k."""
        T, J = s.tool()
        F = self.wrench(self.ref.T_S_E[k], T, J, s.qd)
        return J.T @ F + self.null(k, J, self.ref.q_t[k], s) + s.bias + s.tau_payload


class NullSpace:
    """A joint posture pull to the measured-joint target in the task's null space:
    tau_n - J^T (J J^T)^-1 J tau_n, (J J^T)^-1 refreshed every ``every`` steps (J changes little in 10 ms)."""

    def __init__(self, stiffness, damping, every: int = 10):
        if damping is None:
            raise ConfigError(
                "config error: controller.null_damping=null: expected one value per joint, N*m*s/rad "
                "(with_robot_gains fills the robot's nominal robot.null_damping)"
            )
        self.Kn = np.asarray(stiffness, float)
        self.Dn = np.asarray(damping, float)
        self.every = every
        self._JJt_inv = None
        self._reg = 1e-6 * np.eye(6)
        self._tau = self._damp = None  # buffers of the joints' size (this runs at 1 kHz: no per-step allocation)

    def reset(self) -> None:
        self._JJt_inv = None

    def __call__(self, k: int, J: np.ndarray, q_t: np.ndarray, s: ControlState) -> np.ndarray:
        """The null-space torque (7,), N m: a buffer of this object, overwritten at the next call (this runs at
        1 kHz: no per-step allocation; ``y.dot(J)`` is ``J.T @ y`` to the bit at a third of its call cost)."""
        if k % self.every == 0 or self._JJt_inv is None:
            self._JJt_inv = np.linalg.inv(J @ J.T + self._reg)
            if self._tau is None or self._tau.shape != s.q.shape:
                self._tau, self._damp = np.empty_like(s.q), np.empty_like(s.q)
        tau = np.subtract(q_t, s.q, out=self._tau)
        tau *= self.Kn
        tau -= np.multiply(self.Dn, s.qd, out=self._damp)
        tau -= self._JJt_inv.dot(J.dot(tau)).dot(J)
        return tau


def rotation_log_scale(trace: float) -> float:
    """theta / (2 sin theta) of a rotation R with that trace, away from pi (0.5 near the identity):
    log(R) = it x vee(R - R^T)."""
    a = math.acos(max(-1.0, min(1.0, (trace - 1.0) / 2.0)))
    return 0.5 if a < 1e-6 else a / (2.0 * math.sin(a))


def _rotvec(R: np.ndarray) -> np.ndarray:
    """log of a rotation matrix away from pi (pose errors), as a rotation vector (on plain floats: numpy
    scalars cost more than the arithmetic)."""
    r00, r01, r02, r10, r11, r12, r20, r21, r22 = R.ravel().tolist()
    f = rotation_log_scale(r00 + r11 + r22)
    return np.array([f * (r21 - r12), f * (r02 - r20), f * (r10 - r01)])
