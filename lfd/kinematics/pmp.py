"""PMP (passive motion paradigm) redundancy resolution, batched over candidate bases (kind ``solver``).

For each candidate base {S} (pose T_R_S in {R}) the tool {E} follows the reference T_R_G(t):

    q_dot = A (J_b^T Pi - k_h grad h(q)) [+ J^+ V_ref]
    Pi    = [k_l R^T (p_G - p);  k_r log(R^T R_G)]          (R, p: T_S_E = FK(q); targets in {S})

J_b = [R^T Jv; R^T Jw] is the body Jacobian, so J_b^T Pi = J^T [k_l (p_G - p); k_r R log(R^T R_G)]:
the solver evaluates the right-hand form (same number, no extra rotation of J).
``feedforward: true`` (an extension of the paper's law, on by default) adds the reference twist
mapped through J^+ = K^T, K = (J J^T)^-1 J, which the manipulability gradient needs anyway; it
removes the velocity lag of a pure attractor. ``project_cost: true`` projects the cost term into
the null space of J (N = I - J^+ J) so that it cannot pull the tool off the reference.
``cost_limit: true`` caps the cost term's joint speed (``cost_speed``) and, where a velocity limit
binds, shrinks the cost term before the task term. The paper's law is ``law: pmp`` with all three
off: q_dot = A (J_b^T Pi - k_h grad h(q)), scaled as one vector at a velocity limit
(``+experiment=paper``; docs/concepts.md lists what each addition changes).

``law: gauss_newton`` (the default) replaces the attractor by a warm-started Gauss-Newton
correction per reference sample, q_dot = J^+ (gn_gain e / dt + V_ref) + N (-k_h A grad h): the
tool lands on each sample's pose to second order in one step, so one step per sample (and
coarse convergence steps) suffice where the first-order law needs ``substeps`` small ones; the
null-space cost term, its speed cap and every limit are the same. With ``gn_stride`` > 1 (default 1)
it steps only at every gn_stride-th sample (steps at most ``gn_max_dt`` apart): the postures at the
samples in between are interpolated in time (a cubic through the 4 nearest steps') and their errors,
manipulability and cost evaluated in large batches after the loop; the tracking error this leaves is
second order in the step (4x at a stride of 2: ~16 um instead of ~4 um on the synthetic reference).
At placement's batch sizes the batched evaluation costs about what the skipped steps saved, so the
default steps at every sample.

Eager steps (``compile: false``, the default) run in NumPy (lfd.kinematics.numpy_step: few
whole-array calls with the candidates on the last axis; at placement's batch sizes an array call
costs a fraction of torch's); the solver loop writes each sample's row into preallocated arrays.
The torch ``*_lean`` step is the reference it is tested against (``StepFunction(numpy_eager=False)``).

``solve`` also takes a list of B references on one time grid, candidate b tracking its own from its
base (eager steps; the situated replay re-solves all its trials so, in one batch): the same numbers as
B separate solves, to float rounding.

Integration (pmp): explicit Euler with ``substeps`` per reference sample; the target moves within a
sample interval by linear (position) / geodesic (rotation) interpolation. Limits: the joint
velocity vector is scaled down uniformly when any |q_dot_i| exceeds its limit; q is clamped to the
position limits and a clamp marks the candidate ``limit_hit``.

Initial posture q0: from ``robot.home`` the same law (no feedforward, cost on) converges on the
first reference pose for ``converge_s`` seconds of simulated time at ``converge_dt``
(``gn_converge_dt`` for gauss_newton).
"""
from __future__ import annotations

import functools
import math
import os
import sys
import time
from dataclasses import dataclass, field, replace

from typing import Literal

import numpy as np
from pydantic import Field

from lfd.errors import ConfigError, InputError
from lfd.geometry.so3 import so3_exp, so3_log
from lfd.registry import Params, register


class PMPParams(Params):
    law: Literal["gauss_newton", "pmp"] = Field(
        "gauss_newton", description="'gauss_newton': one warm-started J^+ correction per reference sample "
        "(cost gradient in the null space kept); 'pmp': the first-order attractor law with substeps (the paper's with feedforward, project_cost "
        "and cost_limit false)")
    k_l: float = Field(400.0, gt=0, description="position attractor gain (Pi = k_l (p_G - p))")
    k_r: float = Field(100.0, gt=0, description="orientation attractor gain")
    k_h: float = Field(1.0, ge=0, description="cost gradient gain (each cost also has its own weight)")
    gains: float | list[float] = Field(1.0, description="A: joint admittance, a number or 7 numbers (> 0)")
    substeps: int = Field(4, ge=1, le=100, description="Euler substeps per reference sample")
    cost_speed: float = Field(0.25, gt=0, le=1.0,
                              description="the cost term alone moves a joint at most this fraction of its limit")
    feedforward: bool = Field(True, description="add J^+ V_ref (reference twist); false = the paper's law")
    project_cost: bool = Field(True, description="project the cost term into the null space of J")
    cost_limit: bool = Field(True, description="cap the cost term's joint speed at cost_speed and shrink it first "
                             "when a velocity limit binds; false = the paper's sum, only scaled uniformly at a limit")
    converge_s: float = Field(3.0, ge=0, le=60, description="initial convergence phase on the first pose, s")
    converge_dt: float = Field(0.0025, gt=0, le=0.05, description="time step of the convergence phase, s")
    max_dt: float = Field(0.0025, gt=0, le=0.05,
                          description="largest Euler step: substeps = max(substeps, ceil(sample dt / max_dt))")
    transient_s: float = Field(0.0, ge=0, le=600, description="tracking time excluded from error statistics, s")
    hold_unreachable: float = Field(
        0.05, ge=0, description="transient_s = 0: a candidate still this far (m) from the first pose after "
        "the convergence phase (infeasible whatever follows) is held at its posture instead of tracked; its errors "
        "are those of holding still; 0 = track every candidate")
    gn_gain: float = Field(1.0, gt=0, le=1.0, description="gauss_newton: fraction of the error corrected per step")
    gn_max_dt: float = Field(0.02, gt=0, le=0.5, description="gauss_newton: largest step; more steps per sample "
                             "when a sample interval is longer")
    gn_stride: int = Field(1, ge=1, le=50, description="gauss_newton: one step per this many reference samples "
                           "(steps at most gn_max_dt apart); the samples in between get the joint-space interpolation "
                           "of the two steps' postures, their errors and manipulability evaluated in one batch; 1 = a "
                           "step at every sample")
    gn_converge_dt: float = Field(0.05, gt=0, le=0.5, description="gauss_newton: step of the convergence phase, s")
    compile: bool = Field(False, description="torch.compile the step (inductor CPU, needs a C++ compiler, cached on "
                          "disk; falls back to eager with one line); false = the eager step")
    threads: int = Field(1, ge=0, le=256, description="torch threads while solving (1 is fastest at B ~ 100 on a "
                         "shared CPU); 0 = leave torch's setting")


@dataclass
class SolveResult:
    """Batched solution, numpy float64; B candidates x T reference samples."""

    t: np.ndarray  # (T,)
    q: np.ndarray  # (B, T, 7)
    qd: np.ndarray  # (B, T, 7)
    err_pos: np.ndarray  # (B, T) m, |p_G - p_E| at the sample time
    err_rot: np.ndarray  # (B, T) rad, |log(R_E^T R_G)|
    manipulability: np.ndarray  # (B, T) sqrt(det(J J^T))
    cost: np.ndarray  # (B, T) h(q)
    limit_hit: np.ndarray  # (B,) bool: a position limit clamped during tracking
    vel_saturated: np.ndarray  # (B,) fraction of tracking substeps with the velocity scaled down
    q0: np.ndarray  # (B, 7) posture after the convergence phase
    converge_err_pos: np.ndarray  # (B,) m at the end of the convergence phase
    converge_err_rot: np.ndarray  # (B,) rad
    robot_steps: int = 0  # candidate-substeps computed (convergence + tracking)
    solve_s: float = 0.0  # wall time of the loops (excludes compilation when warmed up)
    stats: dict = field(default_factory=dict)

    def error_max(self, transient_s: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
        """Per candidate max position (m) and rotation (rad) error after ``transient_s``."""
        keep = self.t - self.t[0] >= transient_s
        return self.err_pos[:, keep].max(1), self.err_rot[:, keep].max(1)


_PER_CANDIDATE = ("q", "qd", "err_pos", "err_rot", "manipulability", "cost", "limit_hit", "vel_saturated", "q0",
                  "converge_err_pos", "converge_err_rot")


def _interp_reference(t, p, R, substeps):
    """Substep targets in {R}: p (T*n, 3), R (T*n, 3, 3), twist (T*n, 6), dt (T*n,).

    Substep s of interval k starts at t_k + s/n (t_{k+1} - t_k); the last sample is held (twist 0).
    """
    T = len(t)
    n = substeps
    dt = np.diff(t)
    dp = np.diff(p, axis=0)  # (T-1, 3)
    w = so3_log(R[1:] @ np.swapaxes(R[:-1], 1, 2))  # spatial rotation vector over each interval
    f = np.arange(n) / n
    P = p[:-1, None, :] + f[None, :, None] * dp[:, None, :]  # (T-1, n, 3)
    Rs = so3_exp(f[None, :, None] * w[:, None, :]) @ R[:-1, None]  # (T-1, n, 3, 3)
    tw = np.concatenate([dp / dt[:, None], w / dt[:, None]], axis=1)  # (T-1, 6)
    TW = np.repeat(tw[:, None], n, axis=1)
    DT = np.repeat((dt / n)[:, None], n, axis=1)
    # last sample: hold
    P = np.concatenate([P.reshape(-1, 3), np.repeat(p[-1:], n, 0)])
    Rs = np.concatenate([Rs.reshape(-1, 3, 3), np.repeat(R[-1:], n, 0)])
    TW = np.concatenate([TW.reshape(-1, 6), np.zeros((n, 6))])
    DT = np.concatenate([DT.reshape(-1), np.full(n, dt[-1] / n if T > 1 else 0.01 / n)])
    return P, Rs, TW, DT


_SAID: set[str] = set()
# the NumPy step up to this many candidates, the torch step above (measured: NumPy ~2x faster per
# candidate at B = 36, even at ~300, ~2.5x slower at 1000 and more, where the per-call price no longer dominates)
NUMPY_MAX_B = 384


def _say_once(line: str) -> None:
    if line not in _SAID:
        _SAID.add(line)
        print(line, file=sys.stderr, flush=True)


def compile_unavailable() -> str | None:
    """Why torch.compile cannot build the step on this machine, or None when it may."""
    if os.environ.get("LFD_NO_COMPILE", "").strip() not in ("", "0"):
        return "LFD_NO_COMPILE is set"
    try:
        from torch._inductor.cpp_builder import get_cpp_compiler

        get_cpp_compiler()
    except ImportError:
        return None  # another torch layout: let the compile itself decide
    except Exception as e:  # noqa: BLE001  (inductor raises its own types)
        return f"no C++ compiler for torch inductor ({_first_line(e)})"
    return None


def _first_line(e: BaseException) -> str:
    lines = [ln.strip() for ln in str(e).splitlines() if ln.strip()]
    return f"{type(e).__name__}: {lines[0][:160]}" if lines else type(e).__name__


class StepFunction:
    """One solver step (law ``pmp`` or ``gauss_newton``) for a batch, compiled or eager.

    Compiled: the hand-fused elementwise step under torch.compile; if no C++ compiler is found or
    inductor fails, one line on stderr and the eager step (same law, same numbers to rounding).
    Eager: the same step from a few large ops (``*_lean`` kernels).
    """

    def __init__(self, robot, cost, params: PMPParams, compiled: bool, fused_eager: bool = False,
                 numpy_eager: bool = True):
        """``fused_eager``: run the hand-fused form eagerly (the eager path of earlier versions;
        benchmarks compare against it). ``numpy_eager``: the solver loop runs the eager step in
        NumPy (:class:`lfd.kinematics.numpy_step.NumpyStep`, the default); false: the torch
        ``*_lean`` step (the reference it is tested against)."""
        import torch

        from lfd.kinematics.numpy_step import NumpyStep

        self.kin = robot.kernel
        self.cost = cost
        self.p = params
        self.gn = params.law == "gauss_newton"
        self.qd_max = torch.as_tensor(robot.qd_max, dtype=torch.float64)
        self.lo = torch.as_tensor(robot.q_lower, dtype=torch.float64)
        self.hi = torch.as_tensor(robot.q_upper, dtype=torch.float64)
        g = params.gains
        g = [float(g)] * robot.n if isinstance(g, (int, float)) else [float(x) for x in g]
        self.A = torch.as_tensor(g, dtype=torch.float64)
        self.cost_cap = 1.0 / (params.cost_speed * self.qd_max)
        self.compiled = False
        self.unrolled = False
        self.batch_last = False
        self._bl_cache: dict = {}
        self.lean = not fused_eager  # the solver loop feeds a lean step targets already in {S}
        self._fn = self._step if fused_eager else self._step_lean
        self._first = False
        self.numpy_eager = numpy_eager and not fused_eager
        self.fast = self.numpy_eager  # the solver loop calls ``np_step`` (NumPy arrays) instead
        self.np_step = NumpyStep(robot.kernel, cost, params, robot.qd_max, robot.q_lower, robot.q_upper, g)
        if compiled:
            why = compile_unavailable()
            if why:
                self._fallback(why)
            else:
                self.compiled = self.unrolled = self._first = True
                self.lean = self.fast = False
                # batch-last form (vectorised across candidates); a cost that needs the full
                # Hessian tensor keeps the batch-first form
                self.batch_last = not cost.needs_full_hessian
                fn = self._step_batch_last if self.batch_last else self._step
                self._fn = torch.compile(fn, dynamic=True, fullgraph=True)

    def _fallback(self, why: str) -> None:
        _say_once(f"lfd: solver.compile: {why}; running the solver step eagerly instead "
                  "(same results to float rounding, only slower)")
        self.compiled = self.unrolled = self._first = self.batch_last = False
        self.lean = True
        self.fast = self.numpy_eager  # from the next solve on
        self._fn = self._step_lean

    def _limit(self, q, qd_task, qd_null, dt):
        """Cost-speed cap, velocity limits (shrink the cost term first, then scale uniformly), Euler
        step and position clamp. Elementwise: the same on both paths."""
        import torch

        if not self.p.cost_limit:  # the paper's q_dot as one vector: scaled uniformly at a velocity limit
            return self._clamp(q, qd_task + qd_null, dt)
        # the cost term alone moves no joint faster than cost_speed x its limit
        c_ratio = (qd_null.abs() * self.cost_cap).amax(-1, keepdim=True)
        qd_null = qd_null / torch.clamp(c_ratio, min=1.0)
        # largest alpha in [0, 1] with |qd_task + alpha qd_null| <= qd_max per joint
        room = torch.where(qd_null > 0, self.qd_max, -self.qd_max) - qd_task
        a = torch.where(qd_null != 0, room / torch.where(qd_null != 0, qd_null, 1.0), 1e300)
        alpha = torch.clamp(a.amin(-1, keepdim=True), 0.0, 1.0)
        return self._clamp(q, qd_task + alpha * qd_null, dt)

    def _clamp(self, q, qd, dt):
        """Uniform velocity scaling, Euler step and position clamp."""
        import torch

        ratio = (qd.abs() / self.qd_max).amax(-1, keepdim=True)
        sat = ratio > 1.0 + 1e-9
        qd = qd / torch.clamp(ratio, min=1.0)
        qn = q + dt * qd
        hit = ((qn < self.lo) | (qn > self.hi)).any(-1)
        qn = torch.clamp(qn, self.lo, self.hi)
        return qn, qd, hit, sat.squeeze(-1)

    def _step(self, q, R_SR, t_SR, R_G, p_G, tw, dt, k_l, k_r, k_h, ff):
        """q (B,7); base R_SR (B,3,3), t_SR (B,3) = {R} in {S}; target in {R}: R_G (3,3), p_G (3,),
        twist tw (6,) spatial in {R}; dt, k_l, k_r, ff 0-d tensors; k_h (B,) per candidate.
        The hand-fused elementwise form (fuses under torch.compile)."""
        import torch

        from lfd.geometry.torch_so3 import so3_log

        kin = self.kin
        R_E, p_E, z, o = kin.fk(q)
        J = kin.jacobian(z, o, p_E)
        A = (J.unsqueeze(2) * J.unsqueeze(1)).sum(-1)  # J J^T (B,6,6)
        K, logdet = _solve(A, J, self.unrolled)
        H = kin.hessian(J) if self.cost.needs_hessian else None
        h, g = self.cost.value_grad(q, J, H, K, logdet)
        # targets in {S}
        pG = (R_SR * p_G).sum(-1) + t_SR  # (B,3)
        RG = (R_SR.unsqueeze(-1) * R_G).sum(-2)  # R_SR @ R_G
        e_p = pG - p_E
        R_err = (R_E.unsqueeze(-1) * RG.unsqueeze(-2)).sum(-3)  # R_E^T RG
        r = so3_log(R_err)
        e_r = (R_E * r.unsqueeze(-2)).sum(-1)  # R_E r: the error in {S}
        v = torch.cat([(R_SR * tw[:3]).sum(-1), (R_SR * tw[3:]).sum(-1)], -1)  # twist in {S}
        if self.gn:  # J^+ (gain e / dt + v)
            w = torch.cat([e_p, e_r], -1) * (self.p.gn_gain / torch.clamp(dt, min=1e-12)) + ff * v
            qd_task = (K * w.unsqueeze(-1)).sum(1)
        else:  # A J^T Pi + J^+ v
            Pi = torch.cat([k_l * e_p, k_r * e_r], -1)  # (B,6)
            qd_task = self.A * (J * Pi.unsqueeze(-1)).sum(1) + ff * (K * v.unsqueeze(-1)).sum(1)
        qd_null = -k_h.unsqueeze(-1) * (self.A * g)
        if self.p.project_cost:  # (I - J^+ J) A g
            qd_null = qd_null - (K * (J * qd_null.unsqueeze(1)).sum(-1, keepdim=True)).sum(1)
        qn, qd, hit, sat = self._limit(q, qd_task, qd_null, dt)
        ep = torch.sqrt((e_p * e_p).sum(-1))
        er = torch.sqrt((r * r).sum(-1))
        return qn, qd, ep, er, torch.exp(0.5 * logdet), h, hit, sat

    def _step_batch_last(self, q, R_SR, t_SR, R_G, p_G, tw, dt, k_l, k_r, k_h, ff):
        """:meth:`_step` with the candidates on the last axis inside (the compiled form); the same
        arguments and results (batch first)."""
        import torch

        from lfd.kinematics import chain_kernel as ck

        kin = self.kin
        R_E, p_E, z, o = ck.fk_batch_last(kin, q.transpose(0, 1))
        J = ck.jacobian_batch_last(z, o, p_E)  # (6, n, B)
        A = [[(J[i] * J[j]).sum(0) for j in range(i + 1)] for i in range(6)]  # lower triangle of J J^T
        K, logdet = ck.spd_solve_logdet_batch_last(A, J)
        H = ck.LazyHessianBatchLast(J, K) if self.cost.needs_hessian else None
        Kf = H.K_first if H is not None else K.permute(2, 0, 1)
        h, g = self.cost.value_grad(q, J.permute(2, 0, 1), H, Kf, logdet)
        Rs = R_SR.permute(1, 2, 0)  # (3, 3, B)
        pG = (Rs * p_G[None, :, None]).sum(1) + t_SR.transpose(0, 1)
        RG = (Rs.unsqueeze(2) * R_G[None, :, :, None]).sum(1)  # R_SR @ R_G
        e_p = pG - p_E
        r = ck.so3_log_batch_last((R_E.unsqueeze(2) * RG.unsqueeze(1)).sum(0))  # log(R_E^T RG)
        e_r = (R_E * r.unsqueeze(0)).sum(1)  # R_E r: the error in {S}
        v = torch.cat([(Rs * tw[:3][None, :, None]).sum(1), (Rs * tw[3:][None, :, None]).sum(1)], 0)
        if self.gn:
            w = torch.cat([e_p, e_r], 0) * (self.p.gn_gain / torch.clamp(dt, min=1e-12)) + ff * v
            qd_task = (K * w.unsqueeze(1)).sum(0)
        else:
            Pi = torch.cat([k_l * e_p, k_r * e_r], 0)
            qd_task = self.A[:, None] * (J * Pi.unsqueeze(1)).sum(0) + ff * (K * v.unsqueeze(1)).sum(0)
        qd_null = -k_h * (self.A[:, None] * g.transpose(0, 1))
        if self.p.project_cost:
            qd_null = qd_null - (K * (J * qd_null.unsqueeze(0)).sum(1, keepdim=True)).sum(0)
        qn, qd, hit, sat = self._limit_batch_last(q.transpose(0, 1), qd_task, qd_null, dt)
        ep = torch.sqrt((e_p * e_p).sum(0))
        er = torch.sqrt((r * r).sum(0))
        # q in and out stays batch-last in memory (see __call__): no transposing copies per step
        return qn.transpose(0, 1), qd.transpose(0, 1), ep, er, torch.exp(0.5 * logdet), h, hit, sat

    def _limit_batch_last(self, q, qd_task, qd_null, dt):
        """:meth:`_limit` on (n, B) tensors."""
        import torch

        qd_max, cap = self.qd_max[:, None], self.cost_cap[:, None]
        c_ratio = (qd_null.abs() * cap).amax(0)
        qd_null = qd_null / torch.clamp(c_ratio, min=1.0)
        room = torch.where(qd_null > 0, qd_max, -qd_max) - qd_task
        a = torch.where(qd_null != 0, room / torch.where(qd_null != 0, qd_null, 1.0), 1e300)
        alpha = torch.clamp(a.amin(0), 0.0, 1.0)
        qd = qd_task + alpha * qd_null
        ratio = (qd.abs() / qd_max).amax(0)
        sat = ratio > 1.0 + 1e-9
        qd = qd / torch.clamp(ratio, min=1.0)
        qn = q + dt * qd
        lo, hi = self.lo[:, None], self.hi[:, None]
        hit = ((qn < lo) | (qn > hi)).any(0)
        return torch.clamp(qn, lo, hi), qd, hit, sat

    def _step_lean(self, q, R_SR, t_SR, R_G, p_G, tw, dt, k_l, k_r, k_h, ff):
        """The same step as :meth:`_step` in few large ops (eager)."""
        import torch

        pG = torch.matmul(R_SR, p_G) + t_SR
        RG = torch.matmul(R_SR, R_G)
        v = torch.matmul(R_SR.unsqueeze(1), tw.view(2, 3, 1)).reshape(-1, 6)  # twist in {S}
        return self.step_S(q, pG, RG, v, float(dt), k_l, k_r, k_h, ff)

    def step_S(self, q, pG, RG, v, dt: float, k_l, k_r, k_h, ff):
        """Eager step with the target already in {S}: pG (B,3), RG (B,3,3), twist v (B,6); dt a float."""
        import torch

        from lfd.kinematics.chain_kernel import LazyHessian

        kin = self.kin
        R_E, p_E, z, o = kin.fk_lean(q)
        J = kin.jacobian_lean(z, o, p_E)
        L, _ = torch.linalg.cholesky_ex(torch.baddbmm(_lean_constants()[0], J, J.transpose(1, 2)))
        K = torch.cholesky_solve(J, L)  # (J J^T)^-1 J
        logdet = 2.0 * torch.log(torch.diagonal(L, dim1=-2, dim2=-1)).sum(-1)
        cost = self.cost
        H = (kin.hessian(J) if cost.needs_full_hessian else LazyHessian(J)) if cost.needs_hessian else None
        h, g = cost.value_grad(q, J, H, K, logdet)
        e_p = pG - p_E
        r = _log_lean(torch.matmul(R_E.transpose(1, 2), RG))
        e_r = torch.matmul(R_E, r.unsqueeze(-1)).squeeze(-1)
        if self.gn:  # J^+ (gain e / dt + v)
            w = torch.cat([e_p, e_r], -1) * (self.p.gn_gain / max(dt, 1e-12)) + ff * v
            qd_task = torch.matmul(w.unsqueeze(1), K).squeeze(1)
        else:
            Pi = torch.cat([k_l * e_p, k_r * e_r], -1)
            qd_task = self.A * torch.matmul(Pi.unsqueeze(1), J).squeeze(1) + ff * torch.matmul(v.unsqueeze(1), K).squeeze(1)
        qd_null = (-k_h).unsqueeze(-1) * (self.A * g)
        if self.p.project_cost:
            u = torch.matmul(J, qd_null.unsqueeze(-1)).transpose(1, 2)  # (B,1,6)
            qd_null = qd_null - torch.matmul(u, K).squeeze(1)
        qn, qd, hit, sat = self._limit(q, qd_task, qd_null, dt)
        ep = torch.linalg.vector_norm(e_p, dim=-1)
        er = torch.linalg.vector_norm(r, dim=-1)
        return qn, qd, ep, er, torch.exp(0.5 * logdet), h, hit, sat

    def _batch_last_args(self, args):
        """q, R_SR, t_SR with the same shapes but the candidates contiguous in memory (the layout
        the batch-last step reads and returns); the per-base constants are converted once."""
        q, R_SR, t_SR = args[:3]
        if q.stride(0) != 1:
            q = q.t().contiguous().t()
        key = (R_SR.data_ptr(), t_SR.data_ptr(), tuple(R_SR.shape))
        if key not in self._bl_cache:
            if len(self._bl_cache) > 4:
                self._bl_cache.clear()
            self._bl_cache[key] = (R_SR.permute(1, 2, 0).contiguous().permute(2, 0, 1), t_SR.t().contiguous().t(),
                                   R_SR, t_SR)  # (the originals keep their memory, so the key stays theirs)
        R_bl, t_bl = self._bl_cache[key][:2]
        return (q, R_bl, t_bl) + tuple(args[3:])

    def __call__(self, *args):
        if self.batch_last:
            args = self._batch_last_args(args)
        if self._first:
            try:
                out = self._fn(*args)
            except Exception as e:  # noqa: BLE001  (a missing compiler or any inductor failure)
                self._fallback(f"torch.compile failed ({_first_line(e)})")
                out = self._fn(*args)
            self._first = False
            return out
        return self._fn(*args)


def _per_candidate(Pt) -> bool:
    """Substep targets in {R}: one reference for all candidates (Pt (M, 3)), or one each (M, B, 3)."""
    return Pt.dim() == 3


def _take(X, i, per: bool):
    """The substep targets of the candidates i: their own (axis 1) when per candidate, else the shared ones."""
    return X[:, i] if per else X


class _TargetsInS:
    """Substep targets in every candidate's {S} (pG, RG, twist), computed in chunks of samples with
    one batched product each instead of three small ones per step. Targets in {R} are one reference's
    (Pt (M, 3), Rt (M, 3, 3), TWt (M, 6)) or one per candidate (Pt (M, B, 3), Rt (M, B, 3, 3), TWt (M, B, 6));
    ``batch_last``: NumPy arrays (3, B), (3, 3, B), (6, B) per substep (the NumPy step's layout)."""

    def __init__(self, R_SR, t_SR, Pt, Rt, TWt, as_numpy: bool = False, batch_last: bool = False):
        self.R_SR, self.t_SR, self.Pt, self.Rt, self.TWt = R_SR, t_SR, Pt, Rt, TWt
        self.as_numpy = as_numpy or batch_last
        self.batch_last = batch_last
        self.per = _per_candidate(Pt)
        self.start, self.cache = -1, None
        B = max(1, R_SR.shape[0])
        # <= ~150 MB of targets; batch-last (NumPy, small batches): chunks that stay in the cache
        self.CHUNK = max(8, 2304 // B) if batch_last else max(1, min(256, 1_000_000 // B))

    def _batch_last(self, sl):
        """pG (M, 3, B), RG (M, 3, 3, B), twist (M, 6, B) for the samples ``sl``: one matrix
        product each with the stacked rotations R_SR (3B, 3)."""
        P, Rm, TW = self.Pt[sl].numpy(), self.Rt[sl].numpy(), self.TWt[sl].numpy()
        M = len(P)
        if self.per:  # each candidate its own targets: one einsum each
            R_SR, t_SR = self.R_SR.numpy(), self.t_SR.numpy()
            pG = np.ascontiguousarray(np.einsum("bij,mbj->mib", R_SR, P) + t_SR.T)
            RG = np.ascontiguousarray(np.einsum("bij,mbjk->mikb", R_SR, Rm))
            V = np.ascontiguousarray(np.einsum("bij,mbkj->mkib", R_SR, TW.reshape(M, -1, 2, 3))).reshape(M, 6, -1)
            return pG, RG, V
        R = self.R_SR.numpy().reshape(-1, 3).T  # (3, 3B): [j; b, i]
        B = R.shape[1] // 3
        pG = np.ascontiguousarray((P @ R).reshape(M, B, 3).transpose(0, 2, 1) + self.t_SR.numpy().T)
        RG = (Rm.transpose(0, 2, 1).reshape(3 * M, 3) @ R).reshape(M, 3, B, 3)
        RG = np.ascontiguousarray(RG.transpose(0, 3, 1, 2))
        V = np.ascontiguousarray((TW.reshape(2 * M, 3) @ R).reshape(M, 2, B, 3).transpose(0, 1, 3, 2)).reshape(M, 6, B)
        return pG, RG, V

    def __getitem__(self, m):
        import torch

        i = m - self.start
        if self.cache is None or not 0 <= i < self.CHUNK:
            self.start, i = m, 0
            sl = slice(m, m + self.CHUNK)
            M = len(self.Pt[sl])
            if self.batch_last:
                self.cache = self._batch_last(sl)
            else:
                if self.per:
                    pG = torch.einsum("bij,mbj->mbi", self.R_SR, self.Pt[sl]) + self.t_SR
                    RG = torch.einsum("bij,mbjk->mbik", self.R_SR, self.Rt[sl])
                    V = torch.einsum("bij,mbkj->mbki", self.R_SR, self.TWt[sl].reshape(M, -1, 2, 3)).reshape(M, -1, 6)
                else:
                    pG = torch.einsum("bij,mj->mbi", self.R_SR, self.Pt[sl]) + self.t_SR
                    RG = torch.einsum("bij,mjk->mbik", self.R_SR, self.Rt[sl])
                    V = torch.einsum("bij,mkj->mbki", self.R_SR, self.TWt[sl].reshape(M, 2, 3)).reshape(M, -1, 6)
                self.cache = (pG.numpy(), RG.numpy(), V.numpy()) if self.as_numpy else (pG, RG, V)
        pG, RG, V = self.cache
        return pG[i], RG[i], V[i]


def _solve(A, J, unrolled):
    from lfd.kinematics.chain_kernel import spd_solve_logdet

    return spd_solve_logdet(A, J, unrolled=unrolled)


def _held_errors(RE_R, pE_R, Pr, Rr, rows: int = 256):
    """Position and rotation errors (H, T) of H fixed tool poses (RE_R (H, 3, 3), pE_R (H, 3), in
    {R}) to T reference poses, shared (Pr (T, 3), Rr (T, 3, 3)) or one reference each (Pr (H, T, 3),
    Rr (H, T, 3, 3)): the angle of RE_R^T Rr from its trace (cos) and skew part (sin axis), both
    linear in Rr: one product per chunk of poses."""
    H, T = len(RE_R), Rr.shape[-3]
    per = Rr.ndim == 4
    ep, er = np.empty((H, T)), np.empty((H, T))
    # entry (k, j) of Rr at 3k + j: (9, T), or (H, 9, T) per pose
    Rf = np.swapaxes(Rr.reshape(H, T, 9), 1, 2) if per else Rr.reshape(T, 9).T
    for r0 in range(0, H, rows):
        E = RE_R[r0:r0 + rows]
        C = np.zeros((len(E), 4, 3, 3))  # coefficients on Rr[k, j]: 2 vee(M) and trace(M), M = E^T Rr
        for a, (i, j) in enumerate(((2, 1), (0, 2), (1, 0))):  # vee_a = (M_ij - M_ji) / 2
            C[:, a, :, j] += 0.5 * E[:, :, i]
            C[:, a, :, i] -= 0.5 * E[:, :, j]
        C[:, 3] = E
        # (einsum, not a BLAS product: on a shared CPU its threads cost more than they save here)
        V = (np.einsum("bak,bkt->bat", C.reshape(len(E), 4, 9), Rf[r0:r0 + rows]) if per
             else np.einsum("bak,kt->bat", C.reshape(len(E), 4, 9), Rf))
        cos = np.clip((V[:, 3] - 1.0) * 0.5, -1.0, 1.0)
        er[r0:r0 + rows] = np.arctan2(np.sqrt(np.einsum("bat,bat->bt", V[:, :3], V[:, :3])), cos)
        P = Pr[r0:r0 + rows] if per else Pr[None]
        d2 = sum((P[..., k] - pE_R[r0:r0 + rows, k, None]) ** 2 for k in range(3))
        ep[r0:r0 + rows] = np.sqrt(d2)
    return ep, er


@functools.cache
def _lean_constants():
    """(eps I6, diagonal / vee indices into a flattened 3x3) for the eager step."""
    import torch

    return (1e-12 * torch.eye(6, dtype=torch.float64), torch.tensor([0, 4, 8]), torch.tensor([7, 2, 3]),
            torch.tensor([5, 6, 1]))


def _log_lean(R):
    """so3_log in few ops; rotations near pi (rare: far from the target) go through the full one."""
    import torch

    from lfd.geometry.torch_so3 import so3_log

    _, diag, va, vb = _lean_constants()
    Rf = R.reshape(-1, 9)
    cos = ((Rf[:, diag].sum(-1) - 1.0) * 0.5).clamp(-1.0, 1.0)
    v = 0.5 * (Rf[:, va] - Rf[:, vb])  # sin(th) * axis
    sin = torch.linalg.vector_norm(v, dim=-1) + 1e-300
    th = torch.atan2(sin, cos)
    small = th < 1e-6
    f = torch.where(small, 1.0 + th * th / 6.0, th / sin)
    r = f.unsqueeze(-1) * v
    near_pi = th > 3.0
    if bool(near_pi.any()):
        r = torch.where(near_pi.unsqueeze(-1), so3_log(R), r)
    return r


@register("solver", "pmp", params=PMPParams)
class PMPSolver:
    def __init__(self, params: PMPParams):
        self.params = params
        if not isinstance(params.gains, (int, float)) and (len(params.gains) != 7 or min(params.gains) <= 0):
            raise ConfigError(f"config error: solver.gains={params.gains}: expected a number or 7 numbers > 0")
        self._steps: dict = {}

    def step_function(self, robot, cost) -> StepFunction:
        key = (id(robot), id(cost))
        if key not in self._steps:
            self._steps[key] = StepFunction(robot, cost, self.params, self.params.compile)
        return self._steps[key]

    def substeps_for(self, t: np.ndarray) -> int:
        """Substeps per sample: at least ``substeps``, more when a sample interval exceeds ``max_dt``."""
        dt_max = float(np.max(np.diff(t)))
        if self.params.law == "gauss_newton":
            return max(1, int(math.ceil(dt_max / self.params.gn_max_dt - 1e-9)))
        return max(self.params.substeps, int(math.ceil(dt_max / self.params.max_dt - 1e-9)))

    def solve(self, robot, cost, T_R_S: np.ndarray, reference, k_h_scale: np.ndarray | None = None,
              q_init: np.ndarray | None = None) -> SolveResult:
        """Track ``reference`` (a lfd.types.Reference in {R}) from every base T_R_S (B, 4, 4).

        ``reference`` may also be a list of B references on one time grid, candidate b tracking its own
        (the same bases and law; eager steps only). ``k_h_scale`` (B,) multiplies k_h per candidate
        (0 = the same run without the cost); ``q_init`` (7,) or (B, 7).
        """
        import torch

        P = self.params
        T_R_S = np.asarray(T_R_S, float)
        if T_R_S.ndim == 2:
            T_R_S = T_R_S[None]
        B = T_R_S.shape[0]
        per = isinstance(reference, (list, tuple))
        refs = list(reference) if per else [reference]
        if per and len(refs) != B:
            raise InputError(f"solver: {len(refs)} references for {B} candidate bases; expected one each")
        t = np.asarray(refs[0].t, float)
        if t.ndim != 1 or len(t) < 2 or np.any(np.diff(t) <= 0):
            raise InputError(f"reference.t: expected >= 2 strictly increasing times, got shape {t.shape}")
        for b, ref in enumerate(refs):
            where = f"reference[{b}]" if per else "reference"
            if b and not np.array_equal(np.asarray(ref.t, float), t):
                raise InputError(f"{where}.t: expected the time grid of reference[0] (one grid for the batch)")
            for name, arr, shape in (("p", ref.p, (len(t), 3)), ("R", ref.R, (len(t), 3, 3))):
                if np.shape(arr) != shape or not np.all(np.isfinite(arr)):
                    raise InputError(f"{where}.{name}: expected finite array of shape {shape}, got {np.shape(arr)}")
        step = self.step_function(robot, cost)
        if per and not (step.lean or step.fast):
            raise ConfigError("config error: solver.compile=true with one reference per candidate; expected "
                              "solver.compile=false (the compiled step takes one reference for the batch)")
        idx = self.step_samples(t)
        ts = t[idx]
        n = self.substeps_for(ts)
        interp = [_interp_reference(ts, np.asarray(r.p, float)[idx], np.asarray(r.R, float)[idx], n) for r in refs]
        if per:  # (M, B, ...): the substeps' targets of every candidate's own reference
            Pm, Rm, TWm = (np.stack([x[k] for x in interp], 1) for k in range(3))
            DTm = interp[0][3]
        else:
            Pm, Rm, TWm, DTm = interp[0]
        f64 = torch.float64
        T_S_R = np.linalg.inv(T_R_S)
        R_SR = torch.as_tensor(T_S_R[:, :3, :3].copy(), dtype=f64)
        t_SR = torch.as_tensor(T_S_R[:, :3, 3].copy(), dtype=f64)
        kh = torch.as_tensor(P.k_h * (np.ones(B) if k_h_scale is None else np.asarray(k_h_scale, float)), dtype=f64)
        k_l = torch.tensor(P.k_l, dtype=f64)
        k_r = torch.tensor(P.k_r, dtype=f64)
        one, zero = torch.tensor(1.0, dtype=f64), torch.tensor(0.0, dtype=f64)
        ff = one if P.feedforward else zero
        Pt = torch.as_tensor(Pm, dtype=f64)
        Rt = torch.as_tensor(Rm, dtype=f64)
        TWt = torch.as_tensor(TWm, dtype=f64)
        DTt = torch.as_tensor(DTm, dtype=f64)
        q = torch.as_tensor(np.broadcast_to(robot.home if q_init is None else q_init, (B, 7)).copy(), dtype=f64)
        threads_before = torch.get_num_threads()
        if P.threads:
            torch.set_num_threads(P.threads)
        try:
            res = self._run(step, q, R_SR, t_SR, Rt, Pt, TWt, DTt, k_l, k_r, kh, ff, one, zero, ts, n, B)
            if len(idx) < len(t):
                res = self._fill_between(step, res, idx, t, refs if per else reference, T_S_R, kh.numpy())
            return res
        finally:
            torch.set_num_threads(threads_before)

    def step_samples(self, t: np.ndarray) -> np.ndarray:
        """Indices of the reference samples the solver steps at: every one, or with ``gn_stride``
        every gn_stride-th (no two more than gn_max_dt apart) and the last."""
        P = self.params
        if P.law != "gauss_newton" or P.gn_stride == 1 or len(t) < 3:
            return np.arange(len(t))
        stride = max(1, min(P.gn_stride, int(math.floor(P.gn_max_dt / float(np.max(np.diff(t))) + 1e-9))))
        idx = np.arange(0, len(t), stride)
        return idx if idx[-1] == len(t) - 1 else np.append(idx, len(t) - 1)

    def _fill_between(self, step, res: SolveResult, idx, t, reference, T_S_R, kh) -> SolveResult:
        """The full-rate solution from the one at the step samples ``idx``: postures in between
        interpolated in time (a cubic through the 4 nearest step samples, clamped to the joint limits;
        linear with fewer than 4), the velocity the step's; errors,
        manipulability and cost evaluated at the interpolated postures in large batches (the eager
        torch kernels: the numbers of the reference step). Held candidates (a constant posture)
        take their manipulability and cost from the step samples."""
        import torch

        from lfd.kinematics.chain_kernel import LazyHessian

        T, B = len(t), res.q.shape[0]
        per = isinstance(reference, (list, tuple))  # one reference per candidate
        seg = np.minimum(np.searchsorted(idx, np.arange(T), side="right") - 1, len(idx) - 2)
        a = (t - t[idx[seg]]) / (t[idx[seg + 1]] - t[idx[seg]])  # 0 at a step sample, 1 at the next
        mid = np.setdiff1d(np.arange(T), idx)
        out = {name: np.empty((B, T) + getattr(res, name).shape[2:]) for name in
               ("q", "qd", "err_pos", "err_rot", "manipulability", "cost")}
        for name in out:
            out[name][:, idx] = getattr(res, name)
        sm = seg[mid]
        if len(idx) >= 4:  # cubic through the 4 nearest step samples (Lagrange; one-sided at the ends)
            w0 = np.clip(sm - 1, 0, len(idx) - 4)
            win = w0[:, None] + np.arange(4)  # (M, 4) step-sample indices
            tw, tm = t[idx[win]], t[mid][:, None]
            wts = np.ones(win.shape)
            for i in range(4):
                for k in range(4):
                    if k != i:
                        wts[:, i] *= (tm[:, 0] - tw[:, k]) / (tw[:, i] - tw[:, k])
            qm = np.einsum("mi,bmij->bmj", wts, res.q[:, win])
            out["q"][:, mid] = np.clip(qm, step.np_step.lo, step.np_step.hi)
        else:
            qa, qb, am = res.q[:, sm], res.q[:, sm + 1], a[mid][None, :, None]
            out["q"][:, mid] = qa + am * (qb - qa)
        out["qd"][:, mid] = res.qd[:, sm]
        held = np.all(res.q == res.q[:, :1], axis=(1, 2)) & np.all(res.qd == 0.0, axis=(1, 2))
        out["q"][held] = res.q[held, :1]  # exactly their posture (the cubic's weights sum to 1 only to rounding)
        out["manipulability"][:, mid] = res.manipulability[:, sm]  # (held; the others are overwritten)
        out["cost"][:, mid] = res.cost[:, sm]
        f64 = torch.float64
        R_SR, t_SR = torch.as_tensor(T_S_R[:, :3, :3], dtype=f64), torch.as_tensor(T_S_R[:, :3, 3], dtype=f64)
        if per:  # (B, M, ...)
            Pr_all = np.stack([np.asarray(r.p, float)[mid] for r in reference])
            Rr_all = np.stack([np.asarray(r.R, float)[mid] for r in reference])
        else:
            Pr_all, Rr_all = np.asarray(reference.p, float)[mid], np.asarray(reference.R, float)[mid]
        p_ref, R_ref = torch.as_tensor(Pr_all, dtype=f64), torch.as_tensor(Rr_all, dtype=f64)
        kin, cost = step.kin, step.cost
        eps = _lean_constants()[0]
        chunk = 4096
        with torch.inference_mode():
            rows = np.nonzero(~held)[0]
            if len(rows):
                ri = torch.as_tensor(rows)
                if per:
                    pG = (torch.einsum("bij,bmj->bmi", R_SR[ri], p_ref[ri]) + t_SR[ri, None]).reshape(-1, 3)
                    RG = torch.matmul(R_SR[ri, None], R_ref[ri]).reshape(-1, 3, 3)
                else:
                    pG = (torch.einsum("bij,mj->bmi", R_SR[ri], p_ref) + t_SR[ri, None]).reshape(-1, 3)
                    RG = torch.matmul(R_SR[ri, None], R_ref[None]).reshape(-1, 3, 3)
                qm = torch.as_tensor(out["q"][np.ix_(rows, mid)].reshape(-1, 7))
                ep, er, mn, h = [], [], [], []
                for c0 in range(0, len(qm), chunk):
                    sl = slice(c0, c0 + chunk)
                    R_E, p_E, z, o = kin.fk_lean(qm[sl])
                    J = kin.jacobian_lean(z, o, p_E)
                    L, _ = torch.linalg.cholesky_ex(torch.baddbmm(eps, J, J.transpose(1, 2)))
                    logdet = 2.0 * torch.log(torch.diagonal(L, dim1=-2, dim2=-1)).sum(-1)
                    H = LazyHessian(J) if cost.needs_hessian and not cost.needs_full_hessian else (
                        kin.hessian(J) if cost.needs_hessian else None)
                    h.append(cost.value(qm[sl], J, H, torch.cholesky_solve(J, L) if cost.value_needs_K else None,
                                        logdet))
                    mn.append(torch.exp(0.5 * logdet))
                    ep.append(torch.linalg.vector_norm(pG[sl] - p_E, dim=-1))
                    er.append(torch.linalg.vector_norm(_log_lean(torch.matmul(R_E.transpose(1, 2), RG[sl])), dim=-1))
                shape, cols = (len(rows), len(mid)), np.ix_(rows, mid)
                out["err_pos"][cols] = torch.cat(ep).reshape(shape).numpy()
                out["err_rot"][cols] = torch.cat(er).reshape(shape).numpy()
                out["manipulability"][cols] = torch.cat(mn).reshape(shape).numpy()
                out["cost"][cols] = torch.cat(h).reshape(shape).numpy()
            rows = np.nonzero(held)[0]
            if len(rows):  # one posture each: the tool pose in {R} once, then products with the reference
                R_E, p_E, _, _ = kin.fk_lean(torch.as_tensor(res.q[rows, 0]))
                T_R_S = np.linalg.inv(T_S_R[rows])
                RE_R = T_R_S[:, :3, :3] @ R_E.numpy()  # (H, 3, 3)
                pE_R = np.einsum("bij,bj->bi", T_R_S[:, :3, :3], p_E.numpy()) + T_R_S[:, :3, 3]
                cols = np.ix_(rows, mid)
                out["err_pos"][cols], out["err_rot"][cols] = _held_errors(
                    RE_R, pE_R, Pr_all[rows] if per else Pr_all, Rr_all[rows] if per else Rr_all)
        return replace(res, t=t, **out)

    def _run(self, step, q, R_SR, t_SR, Rt, Pt, TWt, DTt, k_l, k_r, kh, ff, one, zero, t, n, B, converged=False):
        import torch

        if step._first:  # compile now (or fall back to eager) so that the whole solve runs on one path
            with torch.no_grad():
                step(q, R_SR, t_SR, Rt[0], Pt[0], torch.zeros(6, dtype=q.dtype), DTt[0], k_l, k_r, kh, zero)
        if step.fast and B <= NUMPY_MAX_B:
            return self._run_numpy(step, q, R_SR, t_SR, Rt, Pt, TWt, DTt, k_l, k_r, kh, ff, one, zero, t, n, B,
                                   converged)
        P = self.params
        f64 = torch.float64
        tw0 = torch.zeros(6, dtype=f64)
        t0 = time.perf_counter()
        with torch.no_grad():
            # convergence phase on the first pose
            conv_dt = P.gn_converge_dt if P.law == "gauss_newton" else P.converge_dt
            n_conv = int(math.ceil(P.converge_s / conv_dt - 1e-9)) if P.converge_s > 0 and not converged else 0
            dtc = torch.tensor(conv_dt, dtype=f64)
            R0, P0 = Rt[0], Pt[0]
            if _per_candidate(Pt):  # each candidate's own first pose, in its {S}
                pG0, RG0, _ = _TargetsInS(R_SR, t_SR, Pt[:1], Rt[:1], TWt[:1])[0]
                v0 = torch.zeros(B, 6, dtype=f64)

                def first(q, dt, kh):
                    return step.step_S(q, pG0, RG0, v0, float(dt), k_l, k_r, kh, zero)
            else:
                def first(q, dt, kh):
                    return step(q, R_SR, t_SR, R0, P0, tw0, dt, k_l, k_r, kh, zero)
            for _ in range(n_conv):
                q = first(q, dtc, kh)[0]
            if P.law == "gauss_newton" and n_conv and not converged:
                # coarse null-space steps leave a second-order task error: two pure corrections
                kh0 = torch.zeros_like(kh)
                for _ in range(2):
                    q = first(q, dtc, kh0)[0]
                n_conv += 2
            q0 = q.clone()
            T = len(t)
            if P.hold_unreachable > 0 and P.transient_s == 0 and n_conv and not converged:
                ep_c = first(q0, zero, kh)[2]
                active = ep_c <= P.hold_unreachable
                if not bool(active.all()):
                    return self._run_held(step, q0, active, R_SR, t_SR, Rt, Pt, TWt, DTt, k_l, k_r, kh, ff, one,
                                          zero, t, n, B, n_conv, t0)
            # tracking: one row per reference sample (the first substep's state)
            Q = torch.empty(B, T, 7, dtype=f64)
            QD = torch.empty(B, T, 7, dtype=f64)
            EP, ER, MN, HC = (torch.empty(B, T, dtype=f64) for _ in range(4))
            hit = torch.zeros(B, dtype=torch.bool)
            sat = torch.zeros(B, dtype=f64)
            m = 0
            targets = _TargetsInS(R_SR, t_SR, Pt, Rt, TWt) if step.lean else None
            dts = DTt.tolist()
            for k in range(T):
                for s in range(n):
                    if targets is None:
                        out = step(q, R_SR, t_SR, Rt[m], Pt[m], TWt[m], DTt[m], k_l, k_r, kh, ff)
                    else:
                        out = step.step_S(q, *targets[m], dts[m], k_l, k_r, kh, ff)
                    qn, qd, ep, er, mn, h, hi_, sa = out
                    if s == 0:
                        Q[:, k], QD[:, k], EP[:, k], ER[:, k], MN[:, k], HC[:, k] = q, qd, ep, er, mn, h
                    hit |= hi_
                    sat += sa
                    q = qn
                    m += 1
            solve_s = time.perf_counter() - t0
            if n_conv:
                _, _, ep0, er0, *_ = first(q0, zero, kh)
            else:
                ep0, er0 = EP[:, 0], ER[:, 0]
        return SolveResult(
            t=t, q=Q.numpy(), qd=QD.numpy(), err_pos=EP.numpy(), err_rot=ER.numpy(), manipulability=MN.numpy(),
            cost=HC.numpy(), limit_hit=hit.numpy(), vel_saturated=(sat / (T * n)).numpy(), q0=q0.numpy(),
            converge_err_pos=ep0.numpy(), converge_err_rot=er0.numpy(),
            robot_steps=B * (n_conv + T * n), solve_s=solve_s)

    def _run_numpy(self, step, q, R_SR, t_SR, Rt, Pt, TWt, DTt, k_l, k_r, kh, ff, one, zero, t, n, B, converged):
        """:meth:`_run` with the NumPy step, batch-last (candidates on the last axis): the same
        phases and results; each step writes its sample's row into preallocated arrays."""
        import torch

        P = self.params
        f = step.np_step
        t0 = time.perf_counter()
        with torch.inference_mode(), np.errstate(divide="ignore"):
            R_SR_n, t_SR_n = R_SR.numpy(), t_SR.numpy()
            if _per_candidate(Pt):  # each candidate's own first pose
                pG0, RG0, _ = _TargetsInS(R_SR, t_SR, Pt[:1], Rt[:1], TWt[:1], batch_last=True)[0]
            else:
                pG0 = np.ascontiguousarray((R_SR_n @ Pt[0].numpy() + t_SR_n).T)  # (3, B)
                RG0 = np.ascontiguousarray((R_SR_n @ Rt[0].numpy()).transpose(1, 2, 0))  # (3, 3, B)
            v0 = np.zeros((6, B))
            nkA = np.ascontiguousarray((-kh.numpy()[:, None] * f.A).T)  # (n, B)
            ffv = float(ff)
            q = np.ascontiguousarray(q.numpy().T)
            conv_dt = P.gn_converge_dt if P.law == "gauss_newton" else P.converge_dt
            n_conv = int(math.ceil(P.converge_s / conv_dt - 1e-9)) if P.converge_s > 0 and not converged else 0
            for _ in range(n_conv):
                q = f.step_T(q, pG0, RG0, v0, conv_dt, nkA, 0.0)[0]
            if P.law == "gauss_newton" and n_conv and not converged:
                # coarse null-space steps leave a second-order task error: two pure corrections
                zero_kA = np.zeros_like(nkA)
                for _ in range(2):
                    q = f.step_T(q, pG0, RG0, v0, conv_dt, zero_kA, 0.0)[0]
                n_conv += 2
            q0 = np.ascontiguousarray(q.T)
            T = len(t)
            if P.hold_unreachable > 0 and P.transient_s == 0 and n_conv and not converged:
                ep_c = np.linalg.norm(pG0.T - f.fk(q0)[1], axis=-1)
                active = ep_c <= P.hold_unreachable
                if not bool(active.all()):
                    return self._run_held(step, torch.from_numpy(q0), torch.from_numpy(active), R_SR, t_SR, Rt, Pt,
                                          TWt, DTt, k_l, k_r, kh, ff, one, zero, t, n, B, n_conv, t0)
            # per sample (the first substep's state): q (one row more: the next step's input), qd,
            # err_pos, err_rot, manipulability, cost; limit hit and saturation per substep
            Qb, QD = np.empty((T + 1,) + q.shape), np.empty((T,) + q.shape)
            EP, ER, MN, HC = (np.empty((T, B)) for _ in range(4))
            HIT, SAT = np.empty((T * n, B), bool), np.empty((T * n, B), bool)
            scratch = (np.empty(q.shape), np.empty(B), np.empty(B), np.empty(B), np.empty(B))
            Qb[0] = q
            targets = _TargetsInS(R_SR, t_SR, Pt, Rt, TWt, batch_last=True)
            dts = DTt.tolist()
            m = 0
            for k in range(T):
                for s in range(n):
                    rows = (QD[k], EP[k], ER[k], MN[k], HC[k]) if s == 0 else scratch
                    f.step_T(Qb[k + (s > 0)], *targets[m], dts[m], nkA, ffv, (Qb[k + 1],) + rows + (HIT[m], SAT[m]))
                    m += 1
            solve_s = time.perf_counter() - t0
            Q, QD = (np.ascontiguousarray(X.transpose(2, 0, 1)) for X in (Qb[:T], QD))  # (B, T, n)
            EP, ER, MN, HC = (np.ascontiguousarray(X.T) for X in (EP, ER, MN, HC))  # (B, T)
            hit = np.logical_or.reduce(HIT, 0)
            sat = np.add.reduce(SAT, 0, dtype=float)
            if n_conv:
                _, _, ep0, er0, *_ = f.step_T(np.ascontiguousarray(q0.T), pG0, RG0, v0, 0.0, nkA, 0.0)
            else:
                ep0, er0 = EP[:, 0], ER[:, 0]
        return SolveResult(
            t=t, q=Q, qd=QD, err_pos=EP, err_rot=ER, manipulability=MN, cost=HC, limit_hit=hit,
            vel_saturated=sat / (T * n), q0=q0, converge_err_pos=ep0, converge_err_rot=er0,
            robot_steps=B * (n_conv + T * n), solve_s=solve_s)

    def _run_held(self, step, q0, active, R_SR, t_SR, Rt, Pt, TWt, DTt, k_l, k_r, kh, ff, one, zero, t, n, B,
                  n_conv, t0):
        """Track the ``active`` candidates only; the others hold q0 (errors of holding still, qd = 0)."""
        import torch

        P = self.params
        f64 = torch.float64
        T = len(t)
        ia = torch.nonzero(active).squeeze(-1)
        ih = torch.nonzero(~active).squeeze(-1)
        out_q = torch.empty(B, T, 7, dtype=f64)
        out_qd = torch.empty(B, T, 7, dtype=f64)
        out_qd[ih] = 0.0  # (the tracked rows are written below)
        out_ep, out_er, out_mn, out_h = (torch.empty(B, T, dtype=f64) for _ in range(4))
        hit = torch.zeros(B, dtype=torch.bool)
        sat = torch.zeros(B, dtype=f64)
        per = _per_candidate(Pt)
        if len(ia):
            ib = ia.repeat(2) if step.compiled and len(ia) == 1 else ia  # compiled: keep batches >= 2
            sub = self._run(step, q0[ib].clone(), R_SR[ib], t_SR[ib], _take(Rt, ib, per), _take(Pt, ib, per),
                            _take(TWt, ib, per), DTt, k_l, k_r, kh[ib], ff, one, zero, t, n, len(ib), converged=True)
            if len(ib) != len(ia):
                sub = replace(sub, **{f: getattr(sub, f)[:1] for f in _PER_CANDIDATE})
            out_q[ia], out_qd[ia] = torch.as_tensor(sub.q), torch.as_tensor(sub.qd)
            out_ep[ia], out_er[ia] = torch.as_tensor(sub.err_pos), torch.as_tensor(sub.err_rot)
            out_mn[ia], out_h[ia] = torch.as_tensor(sub.manipulability), torch.as_tensor(sub.cost)
            hit[ia], sat[ia] = torch.as_tensor(sub.limit_hit), torch.as_tensor(sub.vel_saturated) * (T * n)
        # held: one evaluation at q0, then the error to every sample's target (linear in the target)
        qh = q0[ih]
        tw0 = torch.zeros(6, dtype=f64)
        # (the eager step on both paths: the same numbers whether or not the tracking was compiled)
        R0, P0 = (Rt[0, 0], Pt[0, 0]) if per else (Rt[0], Pt[0])  # (manipulability and cost depend on q only)
        _, _, _, _, mn, h, _, _ = step._step_lean(qh, R_SR[ih], t_SR[ih], R0, P0, tw0, zero, k_l, k_r, kh[ih], zero)
        R_E, p_E, _, _ = step.kin.fk_lean(qh)
        R_SRh, t_SRh = R_SR[ih].numpy(), t_SR[ih].numpy()
        RE_R = np.swapaxes(R_SRh, 1, 2) @ R_E.numpy()  # the tool in {R}
        pE_R = np.einsum("bji,bj->bi", R_SRh, p_E.numpy() - t_SRh)
        # each held candidate against its own reference ((T, H, ...) -> (H, T, ...)) or the shared one
        Pr, Rr = (np.swapaxes(Pt[::n, ih].numpy(), 0, 1), np.swapaxes(Rt[::n, ih].numpy(), 0, 1)) if per \
            else (Pt[::n].numpy(), Rt[::n].numpy())
        ep_h, er_h = _held_errors(RE_R, pE_R, Pr, Rr)
        out_q[ih] = qh.unsqueeze(1).expand(-1, T, -1)
        out_ep[ih], out_er[ih] = torch.from_numpy(ep_h), torch.from_numpy(er_h)
        out_mn[ih], out_h[ih] = mn.unsqueeze(1).expand(-1, T), h.unsqueeze(1).expand(-1, T)
        ep0, er0 = out_ep[:, 0].clone(), out_er[:, 0].clone()
        return SolveResult(
            t=t, q=out_q.numpy(), qd=out_qd.numpy(), err_pos=out_ep.numpy(), err_rot=out_er.numpy(),
            manipulability=out_mn.numpy(), cost=out_h.numpy(), limit_hit=hit.numpy(),
            vel_saturated=(sat / (T * n)).numpy(), q0=q0.numpy(), converge_err_pos=ep0.numpy(),
            converge_err_rot=er0.numpy(), robot_steps=B * n_conv + len(ia) * T * n,
            solve_s=time.perf_counter() - t0, stats={"held": int(len(ih))})
