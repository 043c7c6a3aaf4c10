"""The runner of an online adaptation policy (``lfd.control.adaptation``) inside a replay trial.

Both engines call :meth:`Adapter.step` before every ``adaptation.period_s`` of control periods with
the measured joints and the support reaction of the physics steps since the last call. The adapter
passes the reaction through the trial's F/T sensor (:class:`lfd.world.ft_sensor.Stream`: the numbers
the trial's log gets, ``latency_s`` late), asks the policy for a :class:`Command`, bounds it, and
writes the next period's targets: the reference read at its own clock ``tau`` (which the policy may
slow or hold), the joints moved by the correction through the controller model's Jacobian (damped
Gauss-Newton on the tool pose in {S}, one step from the last call's correction), the gripper command and the payload
compensation read at the same clock. Once the clock has run through the plain trial (``plan.adapt_room_s``
shorter than the targets) past the policy's window, the trial is done (``stop``): a trial runs only the
room its held clock used.
"""

from __future__ import annotations

import copy
import math

import numpy as np

from lfd import registry
from lfd.control.adaptation import AdaptationParams, AdaptContext, Command, Observation
from lfd.control.felt_release import gate_for
from lfd.errors import ConfigError
from lfd.kinematics.robot import RobotModel
from lfd.sim.gripper_command import grasp_levels, grasp_state
from lfd.sim.own_model import OwnModel
from lfd.sim.plan import ReplayPlan
from lfd.sim.trial_setup import own_model
from lfd.world import ft_sensor as FT

DLS = 1e-4  # damping of the correction's least squares (m^2): negligible away from singularities
_DLS6 = DLS * np.eye(6)
_WARM_RAD = 0.02  # the last correction seeds the next one when the posture moved less than this (rad, any joint)
_NO_WRENCH = np.zeros((0, 6))
_NO_WRENCH.flags.writeable = False


def _rotmat(w: np.ndarray) -> np.ndarray:
    """Rotation matrix of one rotation vector (Rodrigues; so3_exp without the batch machinery, called
    every period)."""
    x, y, z = float(w[0]), float(w[1]), float(w[2])
    K = np.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]])
    th2 = x * x + y * y + z * z
    if th2 < 1e-16:
        return np.eye(3) + K
    th = math.sqrt(th2)
    return np.eye(3) + (math.sin(th) / th) * K + ((1.0 - math.cos(th)) / th2) * (K @ K)


def _rotvec_small(M: np.ndarray) -> np.ndarray:
    """Rotation vector of a rotation M (3, 3) within pi/2 of the identity (the correction's residual):
    so3_log's first regime, for one matrix without the batch machinery (called every period)."""
    v = 0.5 * np.array([M[2, 1] - M[1, 2], M[0, 2] - M[2, 0], M[1, 0] - M[0, 1]])
    s = math.sqrt(v @ v)
    th = math.atan2(s, 0.5 * (M[0, 0] + M[1, 1] + M[2, 2] - 1.0))
    return v * (1.0 + th * th / 6.0 + 7.0 * th**4 / 360.0 if th < 1e-4 else th / s)


def adaptation_active(plan: ReplayPlan) -> bool:
    """A runner is installed: a policy, or a release that waits to be felt (``task.release.mode=felt``)."""
    return (plan.adaptation is not None and plan.adaptation.name != "none") or plan.task.release.mode == "felt"


def grasp_window(plan: ReplayPlan) -> tuple[float | None, float | None]:
    """(close, open) reference times of the gripper schedule's grasp (None, None: it never closes), s."""
    task = plan.task
    closed = np.flatnonzero(
        grasp_state(
            np.clip(plan.d, 0.0, task.gripper.open_width),
            *grasp_levels(task.part_width, task.gripper.open_width, plan.replay),
        )
    )
    return (float(plan.t[closed[0]]), float(plan.t[closed[-1]])) if closed.size else (None, None)


def adapt_context(plan: ReplayPlan, period_s: float) -> AdaptContext:
    """What every trial's policy knows before it starts (the plan's reference, the demonstrations' wrench)."""
    task = plan.task
    T_R_S = plan.T_R_S_est if plan.T_R_S_est is not None else np.eye(4)
    T_R_E = T_R_S @ RobotModel(plan.robot).fk(plan.q_hat).detach().numpy()
    t_grasp, t_release = grasp_window(plan)
    w = plan.demo_wrench or {}
    sensor = plan.ft_sensor if plan.ft_sensor is not None else FT.FTSensorConfig()
    return AdaptContext(
        t_ref=plan.t,
        T_R_E_ref=T_R_E,
        d_ref=plan.d,
        t_grasp=t_grasp,
        t_release=t_release,
        wrench_t=w.get("t"),
        wrench_mean=w.get("mean"),
        wrench_cov=w.get("cov"),
        task=task,
        period_s=period_s,
        sensor_rate_hz=sensor.rate_hz,
    )


def _section(plan: ReplayPlan):
    """The plan's adaptation section (``none`` where a plan has none: a felt release's runner alone)."""
    return plan.adaptation if plan.adaptation is not None else registry.validate_section("adaptation", {"name": "none"})


def period_steps(plan: ReplayPlan, params) -> int:
    return max(1, int(round(params.period_s / plan.replay.timestep)))


class Adapter:
    """One trial's policy, sensor stream and reference clock; writes the targets it commands in place.

    ``q_t``, ``qd_t`` (n, 7), ``grip``, ``held`` (n,) and optionally ``T_S_E`` (n, 4, 4): the trial's
    own copies of the control-clock targets, overwritten one period ahead."""

    def __init__(
        self,
        plan: ReplayPlan,
        ctx: AdaptContext,
        t_ctrl: np.ndarray,
        base: dict,
        sensor_rng,
        shadow: OwnModel | None = None,
    ):
        self.policy = registry.build("adaptation", _section(plan))
        p = self.p = self.policy.params
        self.policy.reset(ctx)
        self.ctx, self.plan, self.t_ctrl = ctx, plan, t_ctrl
        self.dt = plan.replay.timestep
        self.base = base  # unadapted targets: q_t, qd_t, grip, held, T_S_E (or None)
        # the same four side by side: one linear read for all of them (the same numbers as four)
        self.stacked = np.column_stack([base["q_t"], base["qd_t"], base["grip"], base["held"]])
        self.n = len(t_ctrl)
        # the plain trial's periods: the clock is done with the reference at n_plain (the rest is room)
        self.n_plain = self.n - int(round(float(plan.adapt_room_s) / self.dt))
        self.stop = self.n  # the trial runs periods 0..stop-1
        self.c = period_steps(plan, p)
        sub = int(plan.replay.physics_substeps)
        sensor = plan.ft_sensor if plan.ft_sensor is not None else FT.FTSensorConfig()
        self.stream = FT.Stream(t_ctrl[0], t_ctrl[-1] - t_ctrl[0], self.dt / sub, sensor, copy.deepcopy(sensor_rng))
        self.released = 0  # sensor samples handed to the policy so far
        self.unfed: list[np.ndarray] = []  # physics rows not fed to the sensor yet (outside the window)
        self.p_lo, self.p_hi = self.policy.window()
        self.gate = gate_for(plan.task, base["grip"], t_ctrl, self.c * self.dt, ctx.ref_pose, self.dt)
        self.gate_off = np.zeros(6)  # the gate's descent, part of the offset in force
        self.lo, self.hi = (self.p_lo, self.p_hi) if self.policy.active else (math.inf, -math.inf)
        if self.gate is not None:  # the runner looks where the policy or the gate does
            g_lo, g_hi = self.gate.window()
            self.lo, self.hi = min(self.lo, g_lo), max(self.hi, g_hi)
        self.shadow = shadow or own_model(plan)
        T = plan.T_R_S_est if plan.T_R_S_est is not None else np.eye(4)
        self.R_S_R = T[:3, :3].T
        self.T_R_S = T
        self.consumed = 0  # physics rows of the trial's support reaction handed to the sensor so far
        self.s = 0.0  # the reference clock, in control periods from t_ctrl[0]
        self.offset = np.zeros(6)
        self._moved = False  # the last period's targets carried a correction (the next must rewrite them)
        self._ik = None  # (q, offset, dq) of the last joint correction: the same inputs give the same dq
        self.lim = np.array([p.max_offset_mm * 1e-3, math.radians(p.max_offset_deg)])
        self.step_lim = np.array([p.max_step_mm * 1e-3, math.radians(p.max_step_deg)])
        self.log_t, self.log_tau, self.log_off, self.log_rate, self.log_state = [], [], [], [], []

    # -- the policy's view --------------------------------------------------------------------------
    def _tool(self, q_true: np.ndarray):
        self.shadow.q[:] = q_true
        T, J = self.shadow()
        return T.copy(), J.copy()

    def _pose(self, q_true: np.ndarray) -> np.ndarray:
        self.shadow.q[:] = q_true
        return self.shadow.pose().copy()

    def _sense(self, raw_new: np.ndarray, t_now: float):
        """The tared samples not handed over yet that are ``latency_s`` old by now."""
        st = self.stream
        st.feed(raw_new)
        if st.zero is None:
            return st.ts[:0], _NO_WRENCH
        j0 = self.released
        j1 = j0 + int(np.searchsorted(st.ts[j0 : st.j], t_now - self.p.latency_s + 1e-12, side="right"))
        self.released = j1
        return st.ts[j0:j1], st.tared(j0, j1)

    def _bound(self, cmd: Command) -> tuple[np.ndarray, float]:
        rate = float(cmd.rate) if math.isfinite(float(cmd.rate)) else 1.0
        rate = min(1.0, max(0.0, rate))
        off = np.asarray(cmd.offset, float).reshape(6)
        if np.array_equal(off, self.offset):  # unchanged: already within the bounds
            return self.offset.copy(), rate
        if not np.all(np.isfinite(off)):
            off = self.offset.copy()
        d = off - self.offset
        for sl, lim in ((slice(0, 3), self.step_lim[0]), (slice(3, 6), self.step_lim[1])):
            n = np.linalg.norm(d[sl])
            if n > lim:
                d[sl] *= lim / n
        off = self.offset + d
        for sl, lim in ((slice(0, 3), self.lim[0]), (slice(3, 6), self.lim[1])):
            n = np.linalg.norm(off[sl])
            if n > lim:
                off[sl] *= lim / n
        return off, rate

    # -- the targets -------------------------------------------------------------------------------
    def _read(self, arr: np.ndarray, s: np.ndarray, at=None) -> np.ndarray:
        i, j, f = at if at is not None else self._at(s)
        f = f.reshape((-1,) + (1,) * (arr.ndim - 1))
        return arr[i] * (1.0 - f) + arr[j] * f

    def _at(self, s: np.ndarray):
        """The samples and weights of the linear read at clock positions s (shared by every array)."""
        i = np.clip(np.floor(s).astype(np.int64), 0, self.n - 1)
        return i, np.minimum(i + 1, self.n - 1), s - i

    def _joint_correction(self, q_meas_t: np.ndarray) -> np.ndarray:
        """dq (7,) that moves the controller model's tool by the offset (in {S}) from q_meas_t + dq_est (the
        last one again where both are the same: a held clock, the reference's end)."""
        ik = self._ik
        if ik is not None and np.array_equal(ik[0], q_meas_t) and np.array_equal(ik[1], self.offset):
            return ik[2]
        near = ik is not None and float(np.abs(ik[0] - q_meas_t).max()) < _WARM_RAD  # else from zero (a gap, a jump)
        dq = self._gauss_newton(q_meas_t, ik[2] if near else None)
        self._ik = (q_meas_t.copy(), self.offset.copy(), dq)
        return dq

    def _gauss_newton(self, q_meas_t: np.ndarray, dq_last: np.ndarray | None) -> np.ndarray:
        """Damped Gauss-Newton on the offset's goal: one step from the last call's correction (the offset and
        the posture change little between calls: residuals of a few um), two from zero on the first call."""
        q0 = q_meas_t + self.plan.dq_est
        T0 = self._pose(q0)
        dp = self.R_S_R @ self.offset[:3]
        R_goal = _rotmat(self.R_S_R @ self.offset[3:]) @ T0[:3, :3] if self.offset[3:].any() else T0[:3, :3]
        p_goal = T0[:3, 3] + dp
        dq = np.zeros(len(q_meas_t)) if dq_last is None else dq_last.copy()
        e = np.empty(6)
        for _ in range(2 if dq_last is None else 1):
            T, J = self._tool(q0 + dq)
            e[:3] = p_goal - T[:3, 3]
            e[3:] = _rotvec_small(R_goal @ T[:3, :3].T)
            dq += J.T @ np.linalg.solve(J @ J.T + _DLS6, e)
        return dq

    def step(self, k0: int, k1: int, q_meas: np.ndarray, raw_new: np.ndarray, out: dict) -> bool:
        """Before control periods k0..k1-1: observe, ask the policy, write out[name][k0:k1] for q_t, qd_t,
        grip, held (and T_S_E where present). False: nothing written (the plan's own targets)."""
        t_now = float(self.t_ctrl[k0])
        tau = float(self.t_ctrl[0] + self.s * self.dt)
        if not self.lo <= tau <= self.hi:  # outside the policy's window: the sensor is fed when it wakes
            if len(raw_new):
                self.unfed.append(raw_new)
            return self._advance(k0, k1, t_now, tau, 1.0, out)
        if self.unfed:
            self.stream.feed(np.concatenate(self.unfed))
            self.unfed = []
        ts, w = self._sense(raw_new, t_now)
        q = np.array(q_meas, float)
        np.add(q, self.plan.dq_est, out=self.shadow.q)
        T_S_E = self.shadow.pose()
        grasped = bool(self.base["held"][min(int(round(self.s)), self.n - 1)] > 0.5)
        obs = Observation(
            t=t_now,
            tau=tau,
            ts=ts,
            wrench=w,
            q=q,
            T_R_E=self.T_R_S @ T_S_E,
            T_R_E_ref=self.ctx.ref_pose(tau),
            offset=self.offset - self.gate_off,  # the policy's own correction
            grasped=grasped,
        )
        # while the gate holds, the policy's correction is kept as it was (a force servo would undo the descent)
        asked = self.policy.active and self.p_lo <= tau <= self.p_hi and not (self.gate and self.gate.state == "hold")
        cmd = self.policy(obs) if asked else Command(obs.offset)
        if self.gate is not None:
            cmd.rate = min(float(cmd.rate), self.gate(obs, self.s, k1 - k0, self.policy.events))
            self.gate_off[2] = self.gate.z_offset
            cmd.offset = np.asarray(cmd.offset, float) + self.gate_off
        self.offset, rate = self._bound(cmd)
        return self._advance(k0, k1, t_now, tau, rate, out)

    def _advance(self, k0: int, k1: int, t_now: float, tau: float, rate: float, out: dict) -> bool:
        """Run the reference clock at ``rate`` over periods k0..k1-1 and write their targets with the offset
        in force; False if they are the plan's own (nothing written)."""
        s0 = self.s
        self.s = float(min(s0 + rate * (k1 - k0), self.n - 1))
        self._done(k1)
        moved = bool(self.offset.any())
        if rate == 1.0 and s0 == k0 and not moved and not self._moved:
            # the clock never held and nothing is corrected: the targets are the plan's (already in out)
            self._log(t_now, tau, rate)
            return False
        self._moved = moved
        if rate == 1.0 and s0 == int(s0) and int(s0) + (k1 - k0) <= self.n:  # whole samples: slices
            i = int(s0)
            rows = slice(i, i + (k1 - k0))
            q_t, qd_t = self.base["q_t"][rows], self.base["qd_t"][rows]
            grip, held = self.base["grip"][rows], self.base["held"][rows]
            s = np.arange(i, i + (k1 - k0), dtype=float)
        else:
            s = np.minimum(s0 + rate * np.arange(k1 - k0), self.n - 1)
            if rate == 0.0:  # a held clock: every period reads the same sample
                v = self._read(self.stacked, s[:1])
                v = np.broadcast_to(v, (k1 - k0, v.shape[1]))
            else:
                v = self._read(self.stacked, s)
            nj = (v.shape[1] - 2) // 2  # [q_t, qd_t, grip, held]
            q_t, qd_t = v[:, :nj], v[:, nj : 2 * nj] * rate
            grip, held = v[:, 2 * nj], v[:, 2 * nj + 1]
        if moved:
            q_t = q_t + self._joint_correction(q_t[(k1 - k0) // 2])
        out["q_t"][k0:k1] = q_t
        out["qd_t"][k0:k1] = qd_t
        out["grip"][k0:k1] = grip
        out["held"][k0:k1] = held
        if self.base.get("T_S_E") is not None:
            i = np.clip(np.rint(s).astype(np.int64), 0, self.n - 1)
            T = self.base["T_S_E"][i].copy()
            if np.any(self.offset):
                T[:, :3, :3] = _rotmat(self.R_S_R @ self.offset[3:]) @ T[:, :3, :3]
                T[:, :3, 3] += self.R_S_R @ self.offset[:3]
            out["T_S_E"][k0:k1] = T
        self._log(t_now, tau, rate)
        return True

    def _done(self, k1: int) -> None:
        """The trial ends at k1 once the clock has run through the plain trial, past the policy's window."""
        if self.s >= self.n_plain and self.t_ctrl[0] + self.s * self.dt > self.hi:
            self.stop = k1

    def _log(self, t_now: float, tau: float, rate: float) -> None:
        self.log_t.append(t_now)
        self.log_tau.append(tau)
        self.log_off.append(self.offset.copy())
        self.log_rate.append(rate)
        self.log_state.append(str(self.policy.state))

    def record(self) -> dict:
        """The trial's adaptation log: every call's time, reference clock, offset, rate and state, and the
        policy's events."""
        off = np.array(self.log_off).reshape(-1, 6)
        return {
            "policy": _section(self.plan).name,
            "t": np.array(self.log_t),
            "tau": np.array(self.log_tau),
            "offset": off,
            "rate": np.array(self.log_rate),
            "state": list(self.log_state),
            "events": list(self.policy.events),
        }


def plan_context(plan: ReplayPlan) -> AdaptContext:
    """The context of the plan's adaptation (its call period rounded to whole control periods)."""
    params = registry.build("adaptation", _section(plan)).params
    if not isinstance(params, AdaptationParams):
        raise ConfigError(
            f"adaptation {plan.adaptation.name!r}: its params model must extend "
            f"lfd.control.adaptation.AdaptationParams (period, latency, bounds), got {type(params).__name__}"
        )
    return adapt_context(plan, period_steps(plan, params) * plan.replay.timestep)


def adapter_factory(plan: ReplayPlan):
    """``adapt(t_ctrl, targets, rng) -> Adapter`` for :func:`lfd.sim.trial.run_trial` (None without an active
    adaptation); the context and the kinematics model are built once per worker."""
    if not adaptation_active(plan):
        return None
    ctx = plan_context(plan)
    shadow = own_model(plan)
    return lambda t_ctrl, targets, rng: Adapter(
        plan, ctx, t_ctrl, {k: (None if v is None else v.copy()) for k, v in targets.items()}, rng, shadow
    )
