"""Discrete dynamic movement primitives (Ijspeert et al. 2013) on plain arrays, with the quaternion
(Cartesian) variant for orientation (Koutras & Doulgeri 2020), fitted from several demonstrations.

Transformation and canonical systems (per output dimension, tau = the movement's duration in s):

    tau dz/dt = alpha_z (beta_z (g - y) - z) + f(t),   tau dy/dt = z,   tau dx/dt = -alpha_x x
    f(t) = a x(t) sum_i psi_i w_i / sum_i psi_i

with x(0) = 1, alpha_x = -ln(x_end) so that x(tau) = x_end, psi_i Gaussians evenly spaced in the
phase s = t / tau on [0, 1], and the amplitude a = 1 (``scaling="none"``, the default: demonstrations
that end where they start, as the finger distance and the height of a pick-and-place do, have
g - y0 ~ 0 and would make (g - y0)-scaled weights blow up) or a = g - y0 (``scaling="goal"``,
Ijspeert's scaling). Every movement starts at rest (z(0) = 0).

Orientation: the same linear system on the error e = 2 log(g * conj(q)) = log(G R^T) (a rotation
vector in the frame of {R}) towards the goal e = 0, and q(t) = exp(-e(t)/2) * g, i.e. R(t) = exp(-e) G:
the rotation converges to the goal G along the quaternion exponential, for any angle (e is unwrapped
along time, so a gripper 180 deg from {R}, or a demonstration turning beyond pi, is no special case).

Why closed form: for fixed start, goal and tau the rollout is linear in the weights. The system is
discretised exactly for a forcing term that is piecewise linear between grid times (a first-order
hold, ``steps`` per tau) and run as a second-order IIR filter over all basis functions at once
(``scipy.signal.lfilter``), giving y(t) = g + (y0 - g) h(t) + L(t) (a * w) with no Python loop over
time (h: the free response, L: one forced response per basis function).

Fitting, per demonstration: ``fit="trajectory"`` (default) is the ridge least-squares fit of that
linear map to the trial's samples, so the position error itself is minimised and no numerical
second derivatives of noisy data are needed; the trial is held at its goal for ``hold`` * tau after
its end, so that the late weights keep the rollout there. ``fit="forcing"`` is Ijspeert's fit of the
forcing term tau^2 y'' - alpha_z (beta_z (g - y) - tau y') from numerical derivatives instead.
The model's weights, start and goal are the means over the demonstrations (for the orientation: the
Karcher mean of the goals, and the mean error e0 from them); the covariance at time t is the sample
covariance (ddof = 1) of the demonstrations' own rollouts (each with its own start, goal and
weights), for position exactly the linear map applied to the parameters' covariance.
"""

from __future__ import annotations

from functools import lru_cache
from typing import Literal

import numpy as np
from scipy.linalg import expm
from scipy.signal import lfilter

from lfd.errors import InputError
from lfd.geometry import karcher_mean_so3, matrix_to_quat, quat_to_matrix, so3_exp, so3_log
from lfd.stats.dataset import unwrap_rotvec

Scaling = Literal["none", "goal"]


def phase_basis(s: np.ndarray, n_basis: int, width: float | None = None) -> np.ndarray:
    """(T, n_basis) normalised Gaussians of the phase s = t / tau, centres evenly on [0, 1]."""
    c = np.linspace(0.0, 1.0, n_basis)
    h = width if width is not None else 1.0 / max(n_basis - 1, 1)
    e = np.exp(-0.5 * ((np.asarray(s, np.float64)[:, None] - c[None]) / h) ** 2)
    return e / np.maximum(e.sum(axis=1, keepdims=True), 1e-300)


class _Responses:
    """The DMP's free response a(t) and forced responses L(t) (one column per basis) on a uniform
    grid, for tau, alpha_z, beta_z, alpha_x and the basis; cached per grid length."""

    def __init__(
        self, tau: float, alpha_z: float, beta_z: float, alpha_x: float, n_basis: int, width: float | None, steps: int
    ):
        self.tau, self.alpha_z, self.beta_z, self.alpha_x = tau, alpha_z, beta_z, alpha_x
        self.n_basis, self.width = n_basis, width
        self.h = tau / steps
        A = np.array([[0.0, 1.0], [-alpha_z * beta_z, -alpha_z]]) / tau
        # exact discretisation of ds/dt = A s + b u with u linear over each step (first-order hold)
        M = np.zeros((4, 4))
        M[:2, :2], M[1, 2], M[2, 3] = A, 1.0 / tau, 1.0
        E = expm(M * self.h)
        Phi, P, Q = E[:2, :2], E[:2, 2], E[:2, 3] / self.h  # s+ = Phi s + P u_k + Q (u_{k+1} - u_k)
        self._den = np.array([1.0, -np.trace(Phi), np.linalg.det(Phi)])
        self._Phi, self._P, self._Q = Phi, P - Q, Q  # s+ = Phi s + (P - Q) u_k + Q u_{k+1}
        self._grid: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None

    def grid(self, t_max: float):
        """(t_grid (K,), a (K,), L (K, n_basis)) covering at least [0, t_max] (the longest one so far)."""
        K = int(np.ceil(max(t_max, 2 * self.tau) / self.h - 1e-9)) + 2
        if self._grid is None or len(self._grid[0]) < K:
            Phi, den = self._Phi, self._den
            tg = np.arange(K) * self.h
            # y - g from the initial state [1, 0]: C Phi^k e1, as a filter of an impulse
            imp = np.zeros(K)
            imp[0] = 1.0
            a = lfilter([1.0, -Phi[1, 1]], den, imp)
            x = np.exp(-self.alpha_x * tg / self.tau)
            F = phase_basis(tg / self.tau, self.n_basis, self.width) * x[:, None]  # (K, nb), forcing per unit weight
            v1 = self._P[0] * F + self._Q[0] * np.vstack([F[1:], F[-1:]])  # the two state inputs of step k
            v2 = self._P[1] * F + self._Q[1] * np.vstack([F[1:], F[-1:]])
            # y_k = sum_{j<k} C Phi^(k-1-j) [v1_j, v2_j]: C adj(zI - Phi) / det(zI - Phi), delayed one step
            L = lfilter([0.0, 1.0, -Phi[1, 1]], den, v1, axis=0) + lfilter([0.0, 0.0, Phi[0, 1]], den, v2, axis=0)
            self._grid = (tg, a, L)
        return self._grid

    def at(self, t: np.ndarray):
        """(a (T,), L (T, n_basis)) at arbitrary times t >= 0 (linear between grid times)."""
        t = np.asarray(t, np.float64)
        tg, a, L = self.grid(float(t.max()) if t.size else 0.0)
        i = np.clip(np.floor(t / self.h).astype(int), 0, len(tg) - 2)
        u = np.clip(t / self.h - i, 0.0, 1.0)
        return a[i] * (1 - u) + a[i + 1] * u, L[i] * (1 - u)[:, None] + L[i + 1] * u[:, None]


@lru_cache(maxsize=8)
def _responses(*key) -> _Responses:
    """Shared by the DMPs of one model (position and orientation have the same tau and basis)."""
    return _Responses(*key)


class DMP:
    """A discrete DMP for D-dimensional data, fitted from one or several demonstrations.

    ``fit(ts, ys)``: per-trial times (N_i,) s and values (N_i, D); tau = the common duration
    min_i t_i[-1] unless given; each trial's start is its first sample, its goal its value at tau.
    ``rollout(t, y0, goal)``: the model (mean weights); ``rollouts(t)``: each demonstration's own
    parameters; ``predict(t)``: (mean (T, D), cov (T, D, D)).
    """

    def __init__(
        self,
        n_basis: int = 50,
        alpha_z: float = 25.0,
        beta_z: float | None = None,
        x_end: float = 0.01,
        width: float | None = None,
        ridge: float = 1e-8,
        hold: float = 0.2,
        steps: int = 2500,
        scaling: Scaling = "none",
        fit: Literal["trajectory", "forcing"] = "trajectory",
    ):
        if not 0 < x_end < 1:
            raise ValueError(f"x_end={x_end}; expected 0 < x_end < 1 (the phase left at t = tau)")
        if scaling not in ("none", "goal"):
            raise ValueError(f"scaling={scaling!r}; expected 'none' or 'goal'")
        if fit not in ("trajectory", "forcing"):
            raise ValueError(f"fit={fit!r}; expected 'trajectory' or 'forcing'")
        self.fit_method = fit
        self.n_basis, self.alpha_z = int(n_basis), float(alpha_z)
        self.beta_z = float(beta_z) if beta_z is not None else self.alpha_z / 4.0  # critically damped
        self.alpha_x = -float(np.log(x_end))
        self.width, self.ridge, self.hold, self.steps, self.scaling = width, ridge, hold, int(steps), scaling

    # ---------------------------------------------------------------------------------------------
    def fit(
        self,
        ts: list[np.ndarray],
        ys: list[np.ndarray],
        duration: float | None = None,
        starts: np.ndarray | None = None,
        goals: np.ndarray | None = None,
    ) -> DMP:
        """``starts`` / ``goals`` (n, D) replace each trial's first value / its value at tau."""
        if not len(ts) or len(ts) != len(ys):
            raise InputError(f"dmp: {len(ts)} time arrays and {len(ys)} value arrays; expected the same, at least one")
        ts = [np.asarray(t, np.float64) for t in ts]
        ys = [np.asarray(y, np.float64) for y in ys]
        ys = [y[:, None] if y.ndim == 1 else y for y in ys]
        for i, (t, y) in enumerate(zip(ts, ys)):
            _check_trial(i, t, y)
        if len({y.shape[1] for y in ys}) > 1:
            raise InputError(f"dmp: trials have {sorted({y.shape[1] for y in ys})} dimensions; expected the same")
        self.tau_ = float(duration if duration is not None else min(t[-1] for t in ts))
        if not self.tau_ > 0:
            raise InputError(f"dmp: duration {self.tau_} s; expected > 0 (every trial needs samples after its start)")
        self.R_ = _responses(self.tau_, self.alpha_z, self.beta_z, self.alpha_x, self.n_basis, self.width, self.steps)
        y0 = np.stack([y[0] for y in ys]) if starts is None else np.asarray(starts, np.float64)
        g = (
            np.stack([[np.interp(self.tau_, t, y[:, k]) for k in range(y.shape[1])] for t, y in zip(ts, ys)])
            if goals is None
            else np.asarray(goals, np.float64)
        )
        amp = self._amplitude(y0, g)
        W = []
        for i, (t, y) in enumerate(zip(ts, ys)):
            inside = t <= self.tau_ + 1e-12
            # held at the goal after tau, as densely sampled as the trial itself
            n_hold = int(round(self.hold * inside.sum()))
            t_hold = self.tau_ * (1 + self.hold * np.arange(1, n_hold + 1) / max(n_hold, 1))
            tt = np.concatenate([t[inside], t_hold])
            yy = np.concatenate([y[inside], np.repeat(g[i][None], len(t_hold), 0)])
            if self.fit_method == "trajectory":
                a, B = self.R_.at(tt)
                target = (yy - g[i] - (y0[i] - g[i]) * a[:, None]) / amp[i]  # (N, D) = B w
            else:  # Ijspeert's: the forcing term that makes the trial satisfy the ODE, from its derivatives
                tau, az, bz = self.tau_, self.alpha_z, self.beta_z
                yd = np.gradient(yy, tt, axis=0)
                ydd = np.gradient(yd, tt, axis=0)
                f = tau**2 * ydd - az * (bz * (g[i] - yy) - tau * yd)
                B = phase_basis(tt / tau, self.n_basis, self.width) * np.exp(-self.alpha_x * tt / tau)[:, None]
                target = f / amp[i]
            G = B.T @ B
            lam = self.ridge * np.trace(G) / self.n_basis
            W.append(np.linalg.solve(G + lam * np.eye(self.n_basis), B.T @ target))
        self.weights_ = np.stack(W)  # (n, nb, D)
        self.starts_, self.goals_ = y0, g  # (n, D)
        self.w_, self.y0_, self.g_ = self.weights_.mean(0), y0.mean(0), g.mean(0)
        return self

    def _amplitude(self, y0: np.ndarray, g: np.ndarray) -> np.ndarray:
        if self.scaling == "none":
            return np.ones(np.broadcast_shapes(np.shape(g), np.shape(y0)))
        amp = g - y0
        if np.any(np.abs(amp) < 1e-9):
            k = np.argwhere(np.abs(amp) < 1e-9)[0]
            raise InputError(
                f"dmp.scaling=goal: goal - start = {amp[tuple(k)]:.3g} in dimension {k[-1]}; "
                "expected nonzero (use scaling=none for movements that end where they start)"
            )
        return amp

    # ---------------------------------------------------------------------------------------------
    def _roll(self, t, y0, g, w) -> np.ndarray:
        """(n, T, D) for batched parameters y0, g (n, D) and w (n, nb, D)."""
        a, L = self.R_.at(t)
        amp = self._amplitude(y0, g)
        return g[:, None] + (y0 - g)[:, None] * a[None, :, None] + amp[:, None] * np.einsum("tb,nbd->ntd", L, w)

    def rollout(
        self,
        t: np.ndarray,
        y0: np.ndarray | None = None,
        goal: np.ndarray | None = None,
        weights: np.ndarray | None = None,
    ) -> np.ndarray:
        """(T, D): the model from ``y0`` to ``goal`` (default: the demonstrations' mean start and goal)."""
        y0 = self.y0_ if y0 is None else np.asarray(y0, np.float64)
        g = self.g_ if goal is None else np.asarray(goal, np.float64)
        w = self.w_ if weights is None else np.asarray(weights, np.float64)
        return self._roll(t, y0[None], g[None], w[None])[0]

    def rollouts(self, t: np.ndarray, y0: np.ndarray | None = None, goal: np.ndarray | None = None) -> np.ndarray:
        """(n, T, D): every demonstration's own weights, with its own start and goal unless given."""
        y0 = self.starts_ if y0 is None else np.broadcast_to(np.asarray(y0, np.float64), self.starts_.shape)
        g = self.goals_ if goal is None else np.broadcast_to(np.asarray(goal, np.float64), self.goals_.shape)
        return self._roll(t, y0, g, self.weights_)

    def predict(self, t: np.ndarray):
        mean = self.rollout(t)
        return mean, sample_cov(self.rollouts(t))


def _check_trial(i: int, t: np.ndarray, y: np.ndarray) -> None:
    if t.ndim != 1 or len(t) < 2 or y.ndim != 2 or len(y) != len(t):
        raise InputError(f"dmp: trial {i}: times {t.shape} and values {y.shape}; expected (N,) and (N, D), N >= 2")
    if np.any(np.diff(t) <= 0) or not (np.all(np.isfinite(t)) and np.all(np.isfinite(y))):
        raise InputError(f"dmp: trial {i}: expected strictly increasing, finite times and finite values")


def sample_cov(Y: np.ndarray) -> np.ndarray:
    """(n, T, D) -> (T, D, D): ddof = 1 covariance over the first axis (zeros for n = 1)."""
    dev = Y - Y.mean(0)
    cov = np.einsum("ntd,nte->tde", dev, dev) / max(len(Y) - 1, 1)
    return 0.5 * (cov + np.swapaxes(cov, 1, 2))


def _rotations(R, order: str) -> np.ndarray:
    R = np.asarray(R, np.float64)
    return quat_to_matrix(R, order) if R.shape[-1] == 4 else R


class QuaternionDMP:
    """The orientation DMP: a :class:`DMP` on e = 2 log(g * conj(q)) = log(G R^T) towards e = 0.

    ``fit(ts, rotations)``: per-trial (N_i, 3, 3) matrices, or (N_i, 4) quaternions in ``order``
    ("wxyz" scalar first, "xyzw" scalar last). ``rollout`` returns (T, 3, 3); ``rollout_quat`` the
    quaternions in the named order.
    """

    def __init__(self, **dmp_kw):
        self.dmp = DMP(**dmp_kw)

    def fit(
        self, ts: list[np.ndarray], rotations: list[np.ndarray], duration: float | None = None, order: str = "wxyz"
    ) -> QuaternionDMP:
        ts = [np.asarray(t, np.float64) for t in ts]
        Rs = [_rotations(R, order) for R in rotations]
        for i, (t, R) in enumerate(zip(ts, Rs)):
            if R.shape != (len(t), 3, 3):
                raise InputError(
                    f"dmp: trial {i}: rotations {np.shape(rotations[i])} for {len(t)} times; "
                    f"expected ({len(t)}, 3, 3) matrices or ({len(t)}, 4) quaternions"
                )
        tau = float(duration if duration is not None else min(t[-1] for t in ts))
        # each trial's goal: its rotation at tau, interpolated along the geodesic between samples
        G = np.stack(
            [
                R[j] @ so3_exp(u * so3_log(R[j].T @ R[min(j + 1, len(R) - 1)]))
                for t, R in zip(ts, Rs)
                for j, u in [_bracket(t, tau)]
            ]
        )
        es = [_error_to_goal(t, Gi, R, tau) for t, Gi, R in zip(ts, G, Rs)]
        self.dmp.fit(ts, es, tau, starts=np.stack([e[0] for e in es]), goals=np.zeros((len(es), 3)))
        self.goals_, self.starts_ = G, np.stack([R[0] for R in Rs])
        self.G_ = karcher_mean_so3(G)
        self.tau_ = tau
        return self

    @property
    def R0_(self) -> np.ndarray:
        """The model's start: the mean error e0 over the trials, from the mean goal."""
        return so3_exp(-self.dmp.y0_) @ self.G_

    def rollout(self, t: np.ndarray, R0: np.ndarray | None = None, goal: np.ndarray | None = None) -> np.ndarray:
        """(T, 3, 3) from R0 to ``goal`` (default: the trials' mean start and the Karcher mean of their
        goals). A given R0 turns towards the goal the way the demonstrations did (the branch of
        log(G R0^T) nearest their mean error, which may be beyond pi)."""
        G = self.G_ if goal is None else np.asarray(goal, np.float64)
        e0 = self.dmp.y0_
        if R0 is not None or goal is not None:
            R0 = self.R0_ if R0 is None else np.asarray(R0, np.float64)
            e0 = _nearest_branch(so3_log(G @ R0.T), self.dmp.y0_)
        e = self.dmp.rollout(t, y0=e0, goal=np.zeros(3))
        return so3_exp(-e) @ G

    def rollout_quat(self, t: np.ndarray, order: str = "wxyz", **kw) -> np.ndarray:
        return matrix_to_quat(self.rollout(t, **kw), order)

    def rollouts(self, t: np.ndarray) -> np.ndarray:
        """(n, T, 3, 3): every demonstration's own start, goal and weights."""
        e = self.dmp.rollouts(t)
        return so3_exp(-e) @ self.goals_[:, None]


def _error_to_goal(t: np.ndarray, G: np.ndarray, R: np.ndarray, tau: float) -> np.ndarray:
    """e = log(G R^T) (N, 3), continuous in time and ~0 at tau: unwrapped away from tau both ways,
    so a trial that turns by more than pi reaches its goal at e = 0 rather than at 2 pi."""
    e = so3_log(G @ np.swapaxes(R, 1, 2))
    j = int(np.clip(np.searchsorted(t, tau, side="right") - 1, 0, len(t) - 1))
    back = unwrap_rotvec(e[: j + 1][::-1])[::-1]
    return np.concatenate([back, unwrap_rotvec(e[j:])[1:]])


def _nearest_branch(e: np.ndarray, ref: np.ndarray) -> np.ndarray:
    """The rotation vector equal to e (mod 2 pi along its axis) nearest ref."""
    th = np.linalg.norm(e)
    if th < 1e-12:
        return e
    axis = e / th
    cands = (th + 2 * np.pi * np.arange(-2, 3))[:, None] * axis
    return cands[np.argmin(np.linalg.norm(cands - ref, axis=1))]


def _bracket(t: np.ndarray, tq: float) -> tuple[int, float]:
    j = int(np.clip(np.searchsorted(t, tq, side="right") - 1, 0, max(len(t) - 2, 0)))
    u = float(np.clip((tq - t[j]) / (t[j + 1] - t[j]), 0.0, 1.0)) if len(t) > 1 else 0.0
    return j, u


class PoseDMP:
    """[p, r, d] in the chart at R_ref (r = log(R_ref^T R), see :mod:`lfd.stats.dataset`): a DMP on
    p and d, a :class:`QuaternionDMP` on R = R_ref exp(r). ``predict(t)`` -> (mean (T, 7), cov (T, 7, 7))
    in the chart: the covariance over the demonstrations' own rollouts (jointly over all 7), plus
    ``reg`` * I, plus (``observation_noise``) the covariance of the trials' residuals about them."""

    def __init__(self, reg: float = 0.0, observation_noise: bool = True, **dmp_kw):
        self.reg, self.observation_noise = reg, observation_noise
        self.linear = DMP(**dmp_kw)
        self.orientation = QuaternionDMP(**dmp_kw)

    def fit(
        self, ts: list[np.ndarray], ys: list[np.ndarray], R_ref: np.ndarray, duration: float | None = None
    ) -> PoseDMP:
        self.R_ref = np.asarray(R_ref, np.float64)
        ys = [np.asarray(y, np.float64) for y in ys]
        self.linear.fit(ts, [y[:, [0, 1, 2, 6]] for y in ys], duration)
        self.orientation.fit(ts, [self.R_ref @ so3_exp(y[:, 3:6]) for y in ys], self.linear.tau_)
        # the trials' residuals about their own rollouts (what the smooth primitive does not follow)
        lin, rot = self.linear, self.orientation
        res = []
        for i, (t, y) in enumerate(zip(ts, ys)):
            t = np.asarray(t, np.float64)
            pd = lin._roll(t, lin.starts_[i : i + 1], lin.goals_[i : i + 1], lin.weights_[i : i + 1])[0]
            e = rot.dmp._roll(t, rot.dmp.starts_[i : i + 1], rot.dmp.goals_[i : i + 1], rot.dmp.weights_[i : i + 1])[0]
            res.append(y - self._chart(pd, so3_exp(-e) @ rot.goals_[i]))
        R = np.concatenate(res)
        self.Sigma_y_ = R.T @ R / len(R)
        return self

    def _chart(self, p_d: np.ndarray, R: np.ndarray) -> np.ndarray:
        """[p, r, d] from (..., T, 4) [p, d] and (..., T, 3, 3) rotations, r unwrapped along time."""
        r = so3_log(self.R_ref.T @ R)
        r = unwrap_rotvec(r) if r.ndim == 2 else np.stack([unwrap_rotvec(ri) for ri in r])
        return np.concatenate([p_d[..., :3], r, p_d[..., 3:]], axis=-1)

    def predict(self, t: np.ndarray):
        t = np.asarray(t, np.float64)
        mean = self._chart(self.linear.rollout(t), self.orientation.rollout(t))
        Y = self._chart(self.linear.rollouts(t), self.orientation.rollouts(t))
        cov = sample_cov(Y) + self.reg * np.eye(7)
        if self.observation_noise:
            cov = cov + self.Sigma_y_
        return mean, cov
