"""``controller=variable_impedance``: stiff where the demonstrations agree, compliant where they vary,
and (``feedforward=true``) pressing where the person pressed.

A Cartesian impedance at the tool point, in the controller's own model (the Jacobian and tool pose of
``ControlState.tool``, never the simulator's), mapped to joints through J^T, with a joint posture in
its null space (``lfd.control.controllers.NullSpace``):

    tau = J^T (K(t) e - D(t) v + g(t) w_ff(t)) + N (Kn (q_t - q) - Dn qd) + bias + tau_payload

- K(t) (minimal-intervention control): per axis i of the reference tool frame {E}, from the
  regressor's variance s_i^2(t) there (``lfd.control.schedule``): the normalised precision
  a_i = sigma_ref^2 / (sigma_ref^2 + s_i^2) in (0, 1], k_i = K_min + (K_max - K_min) a_i, then
  bounded in rate (|dk_i/dt| <= stiffness_rate x (K_max - K_min)) by a dilation: the stiffness rises
  *before* a precise phase and falls *after* it. K = R_S_E diag(k) R_S_E^T (position and rotation
  blocks), R_S_E the reference tool orientation.
- D(t) = 2 zeta sqrt(k_i m_i) per axis, m_i the apparent mass (inertia) the tool is damped as.
- Energy tank (passivity, Ferraguti et al. 2013): a raised stiffness stores 1/2 e^T dK e in the spring
  at once; the tank pays it, and is refilled by what the damping dissipates (v^T D v dt), capped at
  ``tank_max``. A change the tank cannot pay without falling below ``tank_min`` is refused (the
  stiffness is held and tried again next step). Each trial logs the tank (``record()``).
- w_ff (``feedforward``): the demonstrations' mean wrench on {R} moved to the reference tool point,
  in {S}, times ``feedforward_gain``, inside the demonstrations' contact window (mean |F| above
  ``contact_force``, eroded so it ramps in after contact begins and out before it ends). In that
  window the position stiffness along the pressing direction is eased to K_min (as a person gives
  way along the force they press with), so the spring does not fight the press.

The runner's torque-limit filter acts after this law, as after every controller.
"""

from __future__ import annotations

import numpy as np
from pydantic import Field, model_validator

from lfd.control.controllers import (
    ControllerParams,
    ControlReference,
    ControlState,
    NullSpace,
    _seven,
    _spread,
    rotation_log_scale,
)
from lfd.control.schedule import dilate, erode
from lfd.registry import register


class VariableImpedanceParams(ControllerParams):
    """``controller=variable_impedance``: the stiffness schedule, the tank and the wrench feedforward."""

    pos_stiffness_min: float = Field(200.0, gt=0, description="K_min at the tool point, N/m")
    pos_stiffness_max: float = Field(1000.0, gt=0, description="K_max at the tool point, N/m")
    rot_stiffness_min: float = Field(5.0, gt=0, description="K_min in rotation, N*m/rad")
    rot_stiffness_max: float = Field(30.0, gt=0, description="K_max in rotation, N*m/rad")
    pos_sigma: float = Field(
        0.002,
        gt=0,
        description="demonstrations' standard deviation along a tool axis at "
        "which the stiffness is half way between K_min and K_max, m",
    )
    rot_sigma: float = Field(0.02, gt=0, description="the same for a rotation axis, rad")
    stiffness_rate: float = Field(
        2.0,
        gt=0,
        description="bound on |dK/dt| as a fraction of (K_max - K_min) per second (2: the whole range in 0.5 s)",
    )
    damping_ratio: float = Field(0.7, gt=0, description="zeta of D = 2 zeta sqrt(K m)")
    apparent_mass: float = Field(1.0, gt=0, description="m of the damping law at the tool point, kg")
    apparent_inertia: float = Field(0.03, gt=0, description="m of the damping law in rotation, kg*m^2")
    null_stiffness: list[float] = Field(
        [10.0], description="null-space pull to q_hat, N*m/rad (one value: every joint)"
    )
    null_damping: list[float] | None = Field(
        None, description="null-space damping, N*m*s/rad (null = the robot's nominal, robot.null_damping)"
    )
    tank_initial: float = Field(0.5, ge=0, description="energy in the tank at the start of a trial, J")
    tank_max: float = Field(2.0, gt=0, description="the tank's capacity (what it can ever pay at once), J")
    tank_min: float = Field(0.01, ge=0, description="the tank never pays below this, J")
    feedforward: bool = Field(False, description="apply the demonstrations' mean wrench at the tool (J^T w)")
    feedforward_gain: float = Field(1.0, ge=0, le=1, description="share of the demonstrated wrench applied")
    contact_force: float = Field(
        1.0,
        gt=0,
        description="the demonstrations are in contact where their mean |F| "
        "on {R} is above this, N (the feedforward's window)",
    )
    feedforward_ramp_s: float = Field(0.1, gt=0, description="the window's ramps in and out, s")
    _k = _seven("null_stiffness")
    _d = _seven("null_damping")
    _k1 = _spread("null_stiffness")
    _d1 = _spread("null_damping")

    def tool_gains(self):
        """K_max and the damping D = 2 zeta sqrt(K_max m) it brings, per block (``lfd.control.gain_bounds``)."""
        out = {}
        for a, m in (("pos", self.apparent_mass), ("rot", self.apparent_inertia)):
            k = getattr(self, f"{a}_stiffness_max")
            out[f"{a}_stiffness_max"] = (a, "stiffness", k)
            out[f"damping_ratio x sqrt({a}_stiffness_max x apparent_{'mass' if a == 'pos' else 'inertia'})"] = (
                a,
                "damping",
                2.0 * self.damping_ratio * float(np.sqrt(k * m)),
            )
        return out

    @model_validator(mode="after")
    def _bounds(self):
        for a in ("pos", "rot"):
            lo, hi = getattr(self, f"{a}_stiffness_min"), getattr(self, f"{a}_stiffness_max")
            if lo > hi:
                raise ValueError(f"{a}_stiffness_min {lo} > {a}_stiffness_max {hi}; expected min <= max")
        if not self.tank_min <= self.tank_initial <= self.tank_max:
            raise ValueError(
                f"tank_initial {self.tank_initial}: expected tank_min ({self.tank_min}) <= "
                f"tank_initial <= tank_max ({self.tank_max}), J"
            )
        return self


def stiffness_schedule(p: VariableImpedanceParams, cov_E: np.ndarray, dt: float) -> np.ndarray:
    """(n, 6) stiffness per tool axis [N/m x3, N*m/rad x3] from the variances on the diagonal of cov_E."""
    var = np.clip(np.diagonal(cov_E, axis1=1, axis2=2), 0.0, None)
    s2 = np.array([p.pos_sigma**2] * 3 + [p.rot_sigma**2] * 3)
    lo = np.array([p.pos_stiffness_min] * 3 + [p.rot_stiffness_min] * 3)
    hi = np.array([p.pos_stiffness_max] * 3 + [p.rot_stiffness_max] * 3)
    k = lo + (hi - lo) * (s2 / (s2 + var))
    return dilate(k, p.stiffness_rate * dt * np.maximum(hi - lo, 1e-12))


def contact_gate(w_S: np.ndarray, p: VariableImpedanceParams, dt: float) -> np.ndarray:
    """(n,) in [0, 1]: 1 inside the demonstrations' contact (mean |F| > contact_force), ramped inside it."""
    inside = (np.linalg.norm(w_S[:, :3], axis=1) > p.contact_force).astype(float)
    inside[[0, -1]] = 0.0  # before and after the clock: no contact (ramps at its ends too)
    return erode(inside, dt / p.feedforward_ramp_s)


@register("controller", "variable_impedance", params=VariableImpedanceParams)
class VariableImpedance:
    """Minimal-intervention Cartesian impedance with an energy tank and the demonstrations' wrench."""

    needs_tool = True
    needs_demo = True

    def __init__(self, params: VariableImpedanceParams):
        self.params = params
        self.null = NullSpace(params.null_stiffness, params.null_damping)
        self.ref: ControlReference | None = None

    def reset(self, ref: ControlReference) -> None:
        """Before each trial: the schedules of K, D and the feedforward on the control clock; the tank filled."""
        p = self.params
        if ref.T_S_E is None or ref.demo is None:
            raise ValueError(
                "variable_impedance needs ControlReference.T_S_E and .demo (the regressor's "
                "covariance on the control clock: lfd.control.schedule.demo_schedule)"
            )
        self.ref = ref
        n = len(ref.q_t)
        self.k_E = stiffness_schedule(p, ref.demo.cov_E, ref.dt)  # (n, 6) per tool axis
        m = np.array([p.apparent_mass] * 3 + [p.apparent_inertia] * 3)
        R = ref.T_S_E[:, :3, :3]
        self.K_S = np.zeros((n, 6, 6))
        self.D_S = np.zeros((n, 6, 6))
        d_E = 2.0 * p.damping_ratio * np.sqrt(self.k_E * m)
        for b in (slice(0, 3), slice(3, 6)):
            self.K_S[:, b, b] = np.einsum("nij,nj,nkj->nik", R, self.k_E[:, b], R)
            self.D_S[:, b, b] = np.einsum("nij,nj,nkj->nik", R, d_E[:, b], R)
        self.w_ff = np.zeros((n, 6))
        self.gate = np.zeros(n)
        if p.feedforward and ref.demo.wrench_S is not None:
            self.gate = contact_gate(ref.demo.wrench_S, p, ref.dt)
            self.w_ff = p.feedforward_gain * self.gate[:, None] * ref.demo.wrench_S
            f = ref.demo.wrench_S[:, :3]
            u = f / np.maximum(np.linalg.norm(f, axis=1, keepdims=True), 1e-12)
            # along the pressing direction u the position stiffness eases to K_min with the gate g:
            # K' = (I - g P) K (I - g P) + g K_min P, P = u u^T (symmetric, positive definite)
            A = np.eye(3) - self.gate[:, None, None] * (u[:, :, None] * u[:, None, :])
            Kp = A @ self.K_S[:, :3, :3] @ A
            self.K_S[:, :3, :3] = Kp + (self.gate * p.pos_stiffness_min)[:, None, None] * u[:, :, None] * u[:, None, :]
        # per step, precomputed: the change of K from the step before and where it changes at all (most
        # steps it does not: then the tank has nothing to pay), and where the feedforward acts
        self.dK_S = np.diff(self.K_S, axis=0, prepend=self.K_S[:1])
        self._moves = np.any(self.dK_S != 0.0, axis=(1, 2)).tolist()
        self._ff = (self.gate > 0.0).tolist()
        self._j = 0  # the step of the schedule whose stiffness is in force (what the tank let through)
        self.K = self.K_S[0]
        self.tank = float(p.tank_initial)
        self.tank_low = self.tank
        self.refused = 0
        self.paid = 0.0
        self.null.reset()
        self._e = np.empty(6)
        self._e_p = self._e[:3]
        self._J = np.empty((6, len(ref.q_t[0])))  # the Jacobian, contiguous (its products cost half)
        # per-step views made once (a list item costs a fifth of an array index); an online policy rewrites
        # the targets in place: their views see it
        self._R_t = list(ref.T_S_E[:, :3, :3])
        self._p_t = list(ref.T_S_E[:, :3, 3])
        self._q_t = list(ref.q_t)
        self._D = list(self.D_S)
        self._T = None  # the tool pose array s.tool() returns, and views of it (_bind)
        self._tank_max, self._dt = float(p.tank_max), float(ref.dt)

    def _bind(self, T: np.ndarray) -> None:
        self._T, self._R_T, self._p = T, T[:3, :3].T, T[:3, 3]

    def _change(self, k: int, e: np.ndarray) -> None:
        """Let the schedule's stiffness at step k into force if the tank can pay what it stores in the spring."""
        j, p = self._j, self.params
        if j == k - 1 and not self._moves[k]:  # the same stiffness: nothing to pay
            self._j, self.K = k, self.K_S[k]
            return
        dK = self.dK_S[k] if j == k - 1 else self.K_S[k] - self.K
        dV = 0.5 * float(e.dot(dK.dot(e)))  # energy the change would put into the spring, J
        if dV <= 0.0 or self.tank - dV >= p.tank_min:
            self._j, self.K = k, self.K_S[k]
            self.tank = min(p.tank_max, self.tank - dV)
            self.paid += max(dV, 0.0)
        else:
            self.refused += 1

    def __call__(self, k: int, s: ControlState) -> np.ndarray:
        """Joint torques (7,) N m at control step k."""
        # 1 kHz in Python: each numpy call costs more than its math, so the law is written in as few as give
        # the same bits (ndarray.dot for @, y.dot(J) for J.T @ y, plain floats for the rotation's log)
        T, J_view = s.tool()
        J = self._J
        J[:] = J_view
        if T is not self._T:
            self._bind(T)
        e = self._e
        np.subtract(self._p_t[k], self._p, out=self._e_p)  # the targets are read at every step: a policy rewrites them
        r00, r01, r02, r10, r11, r12, r20, r21, r22 = self._R_t[k].dot(self._R_T).ravel().tolist()  # R_t R^T
        f = rotation_log_scale(r00 + r11 + r22)
        e[3:] = (f * (r21 - r12), f * (r02 - r20), f * (r10 - r01))
        if self._j != k:
            self._change(k, e)
        v = J.dot(s.qd)
        Dv = self._D[k].dot(v)
        self.tank = min(self._tank_max, self.tank + self._dt * float(v.dot(Dv)))  # what the damper dissipated
        if self.tank < self.tank_low:
            self.tank_low = self.tank
        F = self.K.dot(e)
        F -= Dv
        if self._ff[k]:
            F += self.w_ff[k]
        tau = F.dot(J)
        tau += self.null(k, J, self._q_t[k], s)
        tau += s.bias
        tau += s.tau_payload
        return tau

    def record(self) -> dict:
        """The trial's tank: final and lowest energy (J), what it paid (J), the refused stiffness changes."""
        return {
            "tank_final_J": self.tank,
            "tank_min_J": self.tank_low,
            "tank_paid_J": self.paid,
            "refused_steps": int(self.refused),
            "feedforward_s": float(np.count_nonzero(self.gate > 0) * self.ref.dt) if self.ref else 0.0,
        }
