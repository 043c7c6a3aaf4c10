"""The solver step in NumPy, for the eager (uncompiled) path.

At placement's batch sizes (tens to a few hundred candidates) an eager step costs mostly the fixed
price of each array call: NumPy's small calls cost a fraction of torch's (a stacked 4x4 product
about 3x less, an elementwise op about 2x), so the same step written with NumPy arrays runs about
2x faster than the torch eager step at B ~ 36 (and slower above a few hundred candidates: the
solver switches at lfd.kinematics.pmp.NUMPY_MAX_B). Only the 6x6 solve goes through torch (its
batched LAPACK call beats NumPy's), on zero-copy views. The law and the limits are those of
lfd.kinematics.pmp.StepFunction, the costs give their NumPy form (``value_grad_numpy``); the numbers
agree with the torch step to float rounding (tests/kinematics/test_numpy_step.py).
"""
from __future__ import annotations

import numpy as np
import torch

_EPS = 1e-12  # on the diagonal of J J^T, as the torch step
_add, _mul, _max, _min = np.add.reduce, np.multiply.reduce, np.maximum.reduce, np.minimum.reduce
_VA, _VB = (np.array([2, 0, 1]), np.array([1, 2, 0])), (np.array([1, 2, 0]), np.array([2, 0, 1]))


def _skew_map(k: int) -> np.ndarray:
    """G (3k, 9k): x (..., 3k) @ G = [[x_0]_x, ..., [x_k-1]_x] (..., 3, 3k) flattened: the k skew
    matrices side by side, so that [x]_x times the stacked y (..., 1, 3k), summed over the last
    axis, is sum_i x_i cross y_i."""
    G = np.zeros((3, 3, 3))
    for a, b, c in ((0, 1, 2), (1, 2, 0), (2, 0, 1)):  # [x]_x[b, c] = -x_a, [x]_x[c, b] = x_a
        G[a, b, c], G[a, c, b] = -1.0, 1.0
    out = np.zeros((3 * k, 3, 3 * k))
    for i in range(k):
        out[3 * i:3 * i + 3, :, 3 * i:3 * i + 3] = G
    return out.reshape(3 * k, 9 * k)


_SKEW1, _SKEW2 = _skew_map(1), _skew_map(2)


def _sum_last(x):
    """x.sum(-1) for a short last axis as adds of its slices (NumPy's reduce costs ~20 ns per
    output there, several times these adds)."""
    out = x[..., 0] + x[..., 1]
    for i in range(2, x.shape[-1]):
        out += x[..., i]
    return out


class _Hessian:
    """Stands for H where a cost only contracts it with K: <K, dJ_j>_F per joint (see
    lfd.kinematics.chain_kernel.FusedKinematics.hessian_contract), NumPy, joints first, the
    cross products as products with skew matrices."""

    def __init__(self, Jt, Sz, K, K_t):
        self.Jt, self.Sz, self.K, self.K_t = Jt, Sz, K, K_t

    def contract(self, K):
        """torch in and out (a cost without a NumPy form)."""
        return torch.from_numpy(self.contract_numpy(self.K if K is self.K_t else K.numpy()))

    def contract_numpy(self, K):
        Jt, Sz = self.Jt, self.Sz
        B, n = Jt.shape[:2]
        Kt = K.transpose(0, 2, 1)[:, :, None, :]  # (B, n, 1, 6): [Kv, Kw]
        X = _sum_last((Jt @ _SKEW2).reshape(B, n, 3, 6) * Kt)  # Jv x Kv + z x Kw
        negY = _sum_last(Sz * Kt[..., :3])  # z x Kv = -(Kv x z)
        Xc = np.cumsum(X, 1)
        # z_j . sum_{i>j} X_i + Jv_j . sum_{i<=j} Y_i
        return _sum_last(Jt[..., 3:] * (Xc[:, -1:] - Xc) - Jt[..., :3] * np.cumsum(negY, 1))


class NumpyStep:
    """One step of law ``pmp`` or ``gauss_newton`` on NumPy arrays, targets already in {S}.

    ``__call__(q, pG, RG, v, dt, nkA, ff)``: q (B, n), targets pG (B, 3), RG (B, 3, 3), twist
    v (B, 6) in {S}, dt and ff floats, nkA (B, n) = -k_h A per candidate. Returns (q_next, qd,
    err_pos, err_rot, manipulability, cost, limit_hit, saturated) as arrays.
    """

    def __init__(self, kin, cost, params, qd_max, q_lower, q_upper, gains):
        self.n = kin.n
        self.Oc, self.Os, self.O1 = (np.ascontiguousarray(M.numpy()) for M in (kin.Oc, kin.Os, kin.O1))
        self.E4 = np.ascontiguousarray(kin.E4.numpy())
        self.cost = cost
        self.needs_hessian = cost.needs_hessian
        self.full_hessian = cost.needs_full_hessian
        self.kin = kin
        self.gn = params.law == "gauss_newton"
        self.gn_gain = params.gn_gain
        self.k_l, self.k_r = params.k_l, params.k_r
        self.project = params.project_cost
        self.cost_limit = params.cost_limit
        self.qd_max = np.asarray(qd_max, float)
        self.inv_qd_max = 1.0 / self.qd_max
        self.cap = 1.0 / (params.cost_speed * self.qd_max)
        self.lo, self.hi = np.asarray(q_lower, float), np.asarray(q_upper, float)
        self.A = np.asarray(gains, float)
        self.eps_I = _EPS * np.eye(6)
        n = self.n
        W = np.zeros((2 * n + 1, n, 16))
        for i in range(n):
            W[i, i], W[n + i, i] = self.Oc[i].ravel(), self.Os[i].ravel()
        W[2 * n] = self.O1.reshape(n, 16)
        self.W = W.reshape(2 * n + 1, n * 16)
        self._buf = None

    def _buffers(self, B):
        if self._buf is None or self._buf[0].shape[0] != B:
            cs1 = np.empty((B, 2 * self.n + 1))
            cs1[:, -1] = 1.0
            self._buf = (cs1, np.empty((B, self.n, 4, 4)))
        return self._buf

    def fk(self, q):
        """(R_E (B,3,3), p_E (B,3), joint frames F (B,n,4,4)) in {S}: column 2 of F[:, i] is joint
        i's axis, column 3 its origin (a rotation about z leaves both)."""
        n = self.n
        cs1, F = self._buffers(q.shape[0])
        np.cos(q, out=cs1[:, :n])
        np.sin(q, out=cs1[:, n:2 * n])
        L = (cs1 @ self.W).reshape(-1, n, 4, 4)  # cos Oc + sin Os + O1: joint i-1 -> joint i, rotated
        F[:, 0] = L[:, 0]
        for i in range(1, n):
            np.matmul(F[:, i - 1], L[:, i], out=F[:, i])
        T = F[:, -1] @ self.E4
        return T[:, :3, :3], T[:, :3, 3], F  # (F is a buffer: valid until the next call)

    def __call__(self, q, pG, RG, v, dt: float, nkA, ff: float):
        R_E, p_E, F = self.fk(q)
        B, n = q.shape
        z = F[:, :, :3, 2]
        Sz = (z @ _SKEW1).reshape(B, n, 3, 3)  # [z_i]_x
        Jv = _sum_last(Sz * (p_E[:, None, :] - F[:, :, :3, 3])[:, :, None, :])  # z x (p_E - o)
        Jt = np.concatenate([Jv, z], -1)  # (B, n, 6) = J^T
        J = Jt.transpose(0, 2, 1)
        A = J @ Jt
        A += self.eps_I
        LU, piv, _ = torch.linalg.lu_factor_ex(torch.from_numpy(A))
        K_t = torch.linalg.lu_solve(LU, piv, torch.from_numpy(J))  # (J J^T)^-1 J
        K = K_t.numpy()
        det = np.abs(_mul(np.diagonal(LU.numpy(), 0, -2, -1), -1))  # det(J J^T) (SPD: > 0)
        w = np.sqrt(det)
        logdet = np.log(det)
        cost = self.cost
        if cost.needs_hessian:
            H = self.kin.hessian(torch.from_numpy(J)) if self.full_hessian else _Hessian(Jt, Sz, K, K_t)
        else:
            H = None
        h, g = cost.value_grad_numpy(q, J, H, K, logdet)
        # errors: position, and rotation log(R_E^T RG) (angle th; axis from the skew part)
        e_p = pG - p_E
        Re = R_E.transpose(0, 2, 1) @ RG
        cos = np.minimum(np.maximum((np.trace(Re, 0, 1, 2) - 1.0) * 0.5, -1.0), 1.0)
        sv = 0.5 * (Re[:, _VA[0], _VA[1]] - Re[:, _VB[0], _VB[1]])  # sin(th) axis
        sin = np.sqrt(_sum_last(sv * sv))
        th = np.arctan2(sin, cos)
        r = (th / (sin + 1e-300))[:, None] * sv
        if _max(th) > 3.0:  # near pi (far off the target): the full log
            from lfd.geometry.so3 import so3_log

            far = th > 3.0
            r[far] = so3_log(Re[far])
            th = np.where(far, np.sqrt(_add(r * r, -1)), th)
        e_r = (R_E @ r[..., None])[..., 0]  # the error in {S}
        e = np.concatenate([e_p, e_r], -1)
        if self.gn:  # J^+ (gain e / dt + v)
            wv = e * (self.gn_gain / max(dt, 1e-12))
            if ff:
                wv = wv + ff * v
            qd_task = (wv[:, None] @ K)[:, 0]
        else:  # A J^T Pi + J^+ v
            Pi = e * np.repeat([self.k_l, self.k_r], 3)
            qd_task = self.A * (Pi[:, None] @ J)[:, 0]
            if ff:
                qd_task = qd_task + ff * (v[:, None] @ K)[:, 0]
        qd_null = nkA * g
        if self.project:  # (I - J^+ J) qd_null
            qd_null = qd_null - ((J @ qd_null[..., None]).transpose(0, 2, 1) @ K)[:, 0]
        qd_max = self.qd_max
        if self.cost_limit:
            # the cost term alone moves no joint faster than cost_speed x its limit
            qd_null = qd_null / np.maximum(_max(np.abs(qd_null) * self.cap, -1), 1.0)[:, None]
            # largest alpha in [0, 1] with |qd_task + alpha qd_null| <= qd_max per joint
            room = np.where(qd_null > 0, qd_max, -qd_max) - qd_task
            a = np.divide(room, qd_null, out=np.full_like(room, 1e300), where=qd_null != 0)
            alpha = np.minimum(np.maximum(_min(a, -1), 0.0), 1.0)
            qd = qd_task + alpha[:, None] * qd_null
        else:
            qd = qd_task + qd_null
        ratio = _max(np.abs(qd) * self.inv_qd_max, -1)
        sat = ratio > 1.0 + 1e-9
        qd = qd / np.maximum(ratio, 1.0)[:, None]
        qn = q + dt * qd
        qc = np.minimum(np.maximum(qn, self.lo), self.hi)
        hit = np.logical_or.reduce((qn < self.lo) | (qn > self.hi), -1)
        ep = np.sqrt(_sum_last(e_p * e_p))
        return qc, qd, ep, th, w, h, hit, sat
