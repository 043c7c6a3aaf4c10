"""The PMP control law, written once for every backend.

For each candidate base {S} the tool {E} follows the reference T_S_G(t) (targets in {S}):

    q_dot = A (J^T Pi - k_h grad h(q))                    the paper's law (``law: pmp``)
    Pi    = [k_l (p_G - p);  k_r R log(R^T R_G)]           (R, p: T_S_E = FK(q))

J^T Pi is J_b^T [k_l R^T (p_G - p); k_r log(R^T R_G)] with the body Jacobian J_b: the same number,
without rotating J. The project's additions are named terms, each switched by its parameter:

- ``feedforward``: + J^+ V_ref, the reference twist through J^+ = K^T, K = (J J^T)^-1 J (the cost
  gradient needs K anyway): a pure attractor lags a moving target.
- ``project_cost``: the cost term projected into the null space of J, N = I - J^+ J: it cannot pull
  the tool off the reference.
- ``cost_limit``: the cost term alone moves no joint faster than ``cost_speed`` x its limit, and at a
  velocity limit it shrinks before the task term does (the paper: the sum scaled as one vector).
- ``law: gauss_newton``: the attractor replaced by a warm-started Gauss-Newton correction per
  sample, q_dot = J^+ (gn_gain e / dt + V_ref) + N (-k_h A grad h): the tool lands on each sample's
  pose to second order in one step, so one step per sample suffices where the first-order law needs
  small substeps.

Then the joint velocity vector is scaled down uniformly when any |q_dot_i| exceeds its limit, q
steps by explicit Euler and is clamped to the position limits (a clamp marks ``limit_hit``).

The law reads the backend's arrays only through ``ops`` (:class:`lfd.kinematics.backend.Ops`): the
products with J and K and the reductions over joints, whose layout (candidates first or last) and
array library the backend chooses. Constants come shaped for that layout (:class:`LawConstants`).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from lfd.errors import ConfigError


@dataclass(frozen=True)
class LawConstants:
    """The law's parameters and the robot's limits, as arrays of the backend's layout (a joint
    column (n, 1) with the candidates last, a row (n,) with them first)."""

    gauss_newton: bool
    gn_gain: float
    project_cost: bool
    cost_limit: bool
    A: Any  # joint admittance
    k_lr: Any  # (6,) [k_l x3, k_r x3] in the task-space layout
    qd_max: Any  # rad/s
    inv_qd_max: Any
    cap: Any  # 1 / (cost_speed qd_max)
    lo: Any  # position limits, rad
    hi: Any

    @classmethod
    def build(cls, params, robot, column, task) -> LawConstants:
        """``column`` shapes a joint vector (n,) and ``task`` a task vector (6,) for the backend."""
        g = params.gains
        A = np.full(robot.n, float(g)) if isinstance(g, (int, float)) else np.asarray(g, float)
        if A.shape != (robot.n,):
            raise ConfigError(f"config error: solver.gains={list(g)}: {A.size} values; the robot has {robot.n} joints")
        qd_max = np.asarray(robot.qd_max, float)
        return cls(
            gauss_newton=params.law == "gauss_newton",
            gn_gain=params.gn_gain,
            project_cost=params.project_cost,
            cost_limit=params.cost_limit,
            A=column(A),
            k_lr=task(np.repeat([params.k_l, params.k_r], 3)),
            qd_max=column(qd_max),
            inv_qd_max=column(1.0 / qd_max),
            cap=column(1.0 / (params.cost_speed * qd_max)),
            lo=column(np.asarray(robot.q_lower, float)),
            hi=column(np.asarray(robot.q_upper, float)),
        )


def joint_velocity(c: LawConstants, ops, J, K, e, v, g, nkA, dt, ff: float):
    """(task term, cost term) of q_dot before any limit. e: the pose error [p_G - p; R log(R^T R_G)]
    and v the reference twist, both in {S}; g = grad h; nkA = -k_h A per candidate; ``ff`` 1 with
    the feedforward, 0 without (and in the convergence phase)."""
    rows = []  # the task-space vectors that multiply K (one batched product for all; ops.row(i): where to write them)
    if c.gauss_newton:  # J^+ (gain e / dt + v)
        w = ops.scale(e, c.gn_gain / ops.floor_dt(dt), ops.row(0))
        if ff:
            w = ops.add_scaled(w, v, ff, ops.row(0))
        rows.append(w)
    elif ff:
        rows.append(ops.scale(v, ff, ops.row(0)))
    qd_null = nkA * g
    if c.project_cost:  # (I - J^+ J) qd_null
        rows.append(ops.J_mul(J, qd_null, ops.row(len(rows))))
    KW = ops.K_mul(K, rows)
    if c.gauss_newton:
        qd_task = KW[0]
    else:  # A J^T Pi + J^+ v
        qd_task = c.A * ops.Jt_mul(J, e * c.k_lr)
        if ff:
            qd_task = qd_task + KW[0]
    if c.project_cost:
        qd_null = qd_null - KW[-1]
    return qd_task, qd_null


def limit_and_step(c: LawConstants, ops, q, qd_task, qd_null, dt, out=(None,) * 4):
    """Cost-speed cap and velocity limits (``cost_limit``: the cost term shrinks first, then the
    vector is scaled uniformly), the Euler step and the position clamp: (q_next, qd, hit, sat).
    ``out``: arrays to write (q_next, qd, hit, sat) into, or None each."""
    if c.cost_limit:
        # the cost term alone moves no joint faster than cost_speed x its limit
        qd_null = qd_null / ops.maximum(ops.joint_max(ops.abs(qd_null) * c.cap), 1.0)
        # largest alpha in [0, 1] with |qd_task + alpha qd_null| <= qd_max per joint (+inf where qd_null = 0)
        a = (c.qd_max - ops.sign(qd_null) * qd_task) / ops.abs(qd_null)
        alpha = ops.minimum(ops.maximum(ops.joint_min(a), 0.0), 1.0)
        qd = qd_task + alpha * qd_null
    else:  # the paper's q_dot as one vector
        qd = qd_task + qd_null
    ratio = ops.joint_max(ops.abs(qd) * c.inv_qd_max)
    sat = ops.greater(ratio, 1.0 + 1e-9, out[3])
    qd = ops.divide(qd, ops.maximum(ratio, 1.0), out[1])
    qn = q + dt * qd
    qc = ops.clamp(qn, c.lo, c.hi, out[0])
    hit = ops.joint_any(qc != qn, out[2])
    return qc, qd, hit, ops.flat(sat)
