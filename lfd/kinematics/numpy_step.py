"""The solver step in NumPy, for the eager (uncompiled) path.

At placement's batch sizes (tens to a few hundred candidates) an eager step costs mostly the fixed
price of each array call, so the step is written to make few calls, each on whole arrays: the
candidates on the last (contiguous) axis ("batch-last": q (n, B), J (6, n, B)), where an
elementwise op or a reduction over joints runs one long inner loop (batch-first, each of them loops
over rows of 3 to 7 and costs several times more). Each link of the chain is one (4B, 4) x (4, 4)
product for all candidates and the joint's rotation a complex multiply; the Jacobian, the cross
products of the manipulability gradient and the rotation log's inputs are one product with a
constant matrix each, the gradient's joint-wise prefix and suffix sums one stacked product with
triangular matrices. J J^T and the products with K are batched products, the 6x6 solve a batched
torch LAPACK call (it beats NumPy's) on zero-copy column-major views. The law and the limits are
those of lfd.kinematics.pmp.StepFunction, the costs give their NumPy form (``value_grad_numpy``,
batch-first views); the numbers agree with the torch step to float rounding
(tests/kinematics/test_numpy_step.py).
"""
from __future__ import annotations

import numpy as np
import torch

_EPS = 1e-12  # on the diagonal of J J^T, as the torch step
_add, _mul, _max, _min = np.add.reduce, np.multiply.reduce, np.maximum.reduce, np.minimum.reduce
_or = np.logical_or.reduce


def _jacobian_map() -> np.ndarray:
    """M (6, 12): J[:, i] = M @ (z_i (x) [p_E - o_i, 1]) flattened (a-major): Jv = z x (p_E - o),
    Jw = z."""
    M = np.zeros((6, 12))
    for r, (a, b) in enumerate(((1, 2), (2, 0), (0, 1))):  # (z x d)_r = z_a d_b - z_b d_a
        M[r, 4 * a + b], M[r, 4 * b + a] = 1.0, -1.0
        M[3 + r, 4 * r + 3] = 1.0
    return M


def _rotation_map() -> np.ndarray:
    """Mr (4, 27): with P[i, j, k] = RG[i, k] R_E[j, k] (so M = RG R_E^T = sum_k P), Mr @ P
    flattened = [sin(th) axis (the vee of M's skew part), trace(M) / 2]."""
    Mr = np.zeros((4, 3, 3))
    for r, (a, b) in enumerate(((2, 1), (0, 2), (1, 0))):
        Mr[r, a, b], Mr[r, b, a] = 0.5, -0.5
    for i in range(3):
        Mr[3, i, i] = 0.5
    return np.repeat(Mr[..., None], 3, -1).reshape(4, 27)


def _pair_maps():
    """The pair products of <K, dJ_j>_F = z_j . sum_{i>j} X_i + Jv_j . sum_{i<=j} Y_i,
    X = Jv x Kv + z x Kw, Y = Kv x z (J rows [Jv; z], K rows [Kv; Kw]): row indices IA into J and
    IB into K (18 products), S (6, 18) with C = S @ products = [Y; X] per joint."""
    pairs = {  # output row: [(J row, K row, sign), ...]
        0: [(5, 1, 1), (4, 2, -1)], 1: [(3, 2, 1), (5, 0, -1)], 2: [(4, 0, 1), (3, 1, -1)],  # Kv x z
        3: [(1, 2, 1), (2, 1, -1), (4, 5, 1), (5, 4, -1)],  # Jv x Kv + z x Kw
        4: [(2, 0, 1), (0, 2, -1), (5, 3, 1), (3, 5, -1)],
        5: [(0, 1, 1), (1, 0, -1), (3, 4, 1), (4, 3, -1)]}
    IA, IB, S = [], [], np.zeros((6, 18))
    for r, terms in pairs.items():
        for a, b, s in terms:
            S[r, len(IA)] = s
            IA.append(a)
            IB.append(b)
    return np.array(IA), np.array(IB), S


def _triangles(n: int) -> np.ndarray:
    """Tri (6, n, n) for C = [Y; X]: rows 0-2 the prefix sums over joints (i <= j), rows 3-5 the
    suffix sums (i > j)."""
    i = np.arange(n)
    lower, upper = (i[None, :] <= i[:, None]).astype(float), (i[None, :] > i[:, None]).astype(float)
    return np.stack([lower] * 3 + [upper] * 3)


_MJ, _MR = _jacobian_map(), _rotation_map()
_IA, _IB, _SG = _pair_maps()
_MJJ = np.concatenate([_MJ, _MJ[_IA]])  # J and the J factors of the 18 pairs in one product


class _Hessian:
    """Stands for H where a cost only contracts it with K: <K, dJ_j>_F per joint (see
    lfd.kinematics.chain_kernel.FusedKinematics.hessian_contract), batch-last inside, batch-first
    (B, n) views out."""

    def __init__(self, JJ, K_bf, K_t, tri):
        self.JJ, self.K_bf, self.K_t, self.tri = JJ, K_bf, K_t, tri  # JJ = [J; J[IA]] (24, n, B); K_bf (B, 6, n)

    def contract(self, K):
        """torch in and out (a cost without a NumPy form)."""
        return torch.from_numpy(self.contract_numpy(self.K_bf if K is self.K_t else K.numpy()))

    def contract_numpy(self, K):
        JJ = self.JJ
        _, n, B = JJ.shape
        P = JJ[6:] * K.transpose(1, 2, 0).take(_IB, 0)  # the 18 (J row, K row) pairs' products
        C = (_SG @ P.reshape(18, n * B)).reshape(6, n, B)  # [Y; X] per joint
        return np.einsum("anb,anb->nb", JJ[:6], self.tri @ C).T  # (B, n) view


class NumpyStep:
    """One step of law ``pmp`` or ``gauss_newton`` on NumPy arrays, targets already in {S}.

    ``__call__(q, pG, RG, v, dt, nkA, ff)``: q (B, n), targets pG (B, 3), RG (B, 3, 3), twist
    v (B, 6) in {S}, dt and ff floats, nkA (B, n) = -k_h A per candidate. Returns (q_next, qd,
    err_pos, err_rot, manipulability, cost, limit_hit, saturated) as arrays. :meth:`step_T` is
    the same step batch-last (the solver loop's form).
    """

    def __init__(self, kin, cost, params, qd_max, q_lower, q_upper, gains):
        self.n = n = kin.n
        self.E4 = np.ascontiguousarray(kin.E4.numpy())
        self.tri = _triangles(n)
        self.cost = cost
        self.full_hessian = cost.needs_full_hessian
        self.kin = kin
        self.gn = params.law == "gauss_newton"
        self.gn_gain = params.gn_gain
        self.k_lr = np.repeat([params.k_l, params.k_r], 3)[:, None]
        self.project = params.project_cost
        self.cost_limit = params.cost_limit
        self.qd_max = np.asarray(qd_max, float)
        self.lo, self.hi = np.asarray(q_lower, float), np.asarray(q_upper, float)
        self.A = np.asarray(gains, float)
        # batch-last (n, 1) columns
        self.qd_max_c, self.inv_qd_max_c = self.qd_max[:, None], (1.0 / self.qd_max)[:, None]
        self.cap_c = (1.0 / (params.cost_speed * self.qd_max))[:, None]
        self.lo_c, self.hi_c, self.A_c = self.lo[:, None], self.hi[:, None], self.A[:, None]
        self.eps_I = _EPS * np.eye(6)
        O = (kin.Oc + kin.O1).numpy()  # the fixed transforms (joint i-1 -> joint i, before the rotation)
        self.O = [np.ascontiguousarray(O[i]) for i in range(n)]
        self.O0c = np.ascontiguousarray(O[0, :3, :2]).view(np.complex128)[:, 0]  # columns 0, 1 as x + iy
        self._buf = None

    def _buffers(self, B):
        if self._buf is None or self._buf["B"] != B:
            n = self.n
            F = np.empty((n, B, 3, 4))  # the top 3 rows of the homogeneous frames ([0 0 0 1] below)
            F[0] = self.O[0][:3]  # columns 2, 3 of joint 0's frame are constant (set once)
            D1 = np.empty((4, n, B))
            D1[3] = 1.0
            self._buf = {"B": B, "F": F, "F2": [F[i].reshape(3 * B, 4) for i in range(n)], "D1": D1,
                         "Fc": [F[i].view(np.complex128)[:, :, 0] for i in range(n)],
                         "e": np.empty((6, B)), "W2": np.empty((B, 2, 6)), "JJ": np.empty((24, n, B)),
                         "eq": np.empty((n, B, 1), np.complex128)}
        return self._buf

    def _chain(self, qT):
        """Joint frames F (n, B, 3, 4) and the tool pose T (B, 3, 4) in {S} for q (n, B) (the
        homogeneous matrices' top rows): column 2 of F[i] is joint i's axis, column 3 its origin (a
        rotation about z leaves both). Each link is one product with the fixed transform for all
        candidates at once (a (3B, 4) x (4, 4)
        matrix product), then the rotation about z on columns 0 and 1 read as complex numbers
        x + iy: (x + iy) e^{-iq} = (cos q x + sin q y) + i (cos q y - sin q x)."""
        n, B = qT.shape
        b = self._buffers(B)
        F2, Fc = b["F2"], b["Fc"]
        eq = b["eq"]  # e^{-iq} (n, B, 1)
        np.cos(qT, out=eq.real[..., 0])
        np.sin(np.negative(qT), out=eq.imag[..., 0])
        np.multiply(self.O0c, eq[0], out=Fc[0])
        for i in range(1, n):
            np.matmul(F2[i - 1], self.O[i], out=F2[i])
            Fc[i] *= eq[i]
        return b["F"], (F2[-1] @ self.E4).reshape(B, 3, 4)  # (F is a buffer: valid until the next call)

    def fk(self, q):
        """(R_E (B,3,3), p_E (B,3), joint frames F (n,B,3,4)) in {S} for q (B, n)."""
        F, T = self._chain(q.T)
        return T[:, :3, :3], T[:, :3, 3], F

    def __call__(self, q, pG, RG, v, dt: float, nkA, ff: float):
        with np.errstate(divide="ignore"):
            out = self.step_T(np.ascontiguousarray(q.T), np.ascontiguousarray(pG.T),
                              np.ascontiguousarray(RG.transpose(1, 2, 0)), np.ascontiguousarray(v.T), dt,
                              np.ascontiguousarray(nkA.T), ff)
        return (out[0].T, out[1].T) + out[2:]

    def step_T(self, q, pG, RG, v, dt: float, nkA, ff: float, out=None):
        """The step batch-last: q (n, B), pG (3, B), RG (3, 3, B), v (6, B), nkA (n, B); returns
        q_next, qd (n, B) and the rest (B,), written into ``out`` (8 arrays of those shapes) when
        given (q_next's may be q's own). The caller ignores divisions by zero
        (``np.errstate(divide="ignore")``: a joint without cost term has no speed bound from it)."""
        o = out or (None,) * 8
        n, B = q.shape
        F, T = self._chain(q)
        buf = self._buffers(B)
        e, W2, JJ = buf["e"], buf["W2"], buf["JJ"]
        Zo = np.ascontiguousarray(F[..., 2:4].transpose(3, 2, 0, 1))  # (2, 3, n, B): z, o
        Tl = np.ascontiguousarray(T.transpose(1, 2, 0))  # (3, 4, B)
        R_E, p_E = Tl[:, :3], Tl[:, 3]
        d1 = buf["D1"]  # [p_E - o, 1] (4, n, B)
        np.subtract(p_E[:, None], Zo[1], out=d1[:3])
        J = JJ[:6]
        np.matmul(_MJJ, (Zo[0, :, None] * d1[None]).reshape(12, n * B), out=JJ.reshape(24, n * B))
        Jt = np.ascontiguousarray(J.transpose(2, 1, 0))  # (B, n, 6): J per candidate column-major (LAPACK's)
        A = np.einsum("anb,cnb->bac", J, J)  # J J^T (B, 6, 6)
        A += self.eps_I
        LU, piv, _ = torch.linalg.lu_factor_ex(torch.from_numpy(A).mT)  # (symmetric: its transpose)
        K_t = torch.linalg.lu_solve(LU, piv, torch.from_numpy(Jt).mT)  # (J J^T)^-1 J (B, 6, n)
        K_bf = K_t.numpy()
        Jbf = Jt.transpose(0, 2, 1)  # (B, 6, n) view
        det = np.abs(_mul(LU.numpy().diagonal(0, 1, 2).T, 0))  # det(J J^T) (SPD: > 0)
        cost = self.cost
        if cost.needs_hessian:
            H = self.kin.hessian(torch.from_numpy(Jbf)) if self.full_hessian else _Hessian(JJ, K_bf, K_t, self.tri)
        else:
            H = None
        h, g = cost.value_grad_numpy(q.T, Jbf, H, K_bf, np.log(det))
        # errors: position, and rotation log(RG R_E^T) = R_E log(R_E^T RG), the error in {S}
        e_p = np.subtract(pG, p_E, out=e[:3])
        V = _MR @ (RG[:, None] * R_E[None]).reshape(27, B)  # [sin(th) axis; trace / 2]
        sv = V[:3]
        sin = np.sqrt(_add(sv * sv, 0))
        th = np.arctan2(sin, V[3] - 0.5, out=o[3])  # (cos = trace / 2 - 1/2 needs no clamp here)
        np.multiply(th / (sin + 1e-300), sv, out=e[3:])
        if _max(th) > 3.0:  # near pi (far off the target): the full log
            from lfd.geometry.so3 import so3_log

            far = th > 3.0
            r = so3_log(np.einsum("ikb,jkb->bij", RG[..., far], R_E[..., far]))
            e[3:, far] = r.T
            th[far] = np.sqrt(_add(r * r, -1))
        # the products with K: [gain e / dt + ff v (gauss_newton) or ff v (pmp); J qd_null (project)]
        kw = W2[:, 0].T  # (6, B) views of the rows (B, 2, 6) that multiply K (B, 6, n)
        if self.gn:  # J^+ (gain e / dt + v)
            np.multiply(e, self.gn_gain / max(dt, 1e-12), out=kw)
            if ff:
                kw += ff * v
        elif ff:
            np.multiply(v, ff, out=kw)
        qd_null = nkA * g.T
        rows = (self.gn or bool(ff)) + self.project
        if self.project:  # (I - J^+ J) qd_null
            np.einsum("anb,nb->ab", J, qd_null, out=W2[:, rows - 1].T)
        if rows:
            KW = np.matmul(W2[:, :rows], K_bf).transpose(1, 2, 0)  # (rows, n, B) view
        if self.gn:
            qd_task = KW[0]
        else:  # A J^T Pi + J^+ v
            qd_task = self.A_c * np.einsum("anb,ab->nb", J, e * self.k_lr)
            if ff:
                qd_task += KW[0]
        if self.project:
            qd_null -= KW[rows - 1]
        qd_max = self.qd_max_c
        if self.cost_limit:
            # the cost term alone moves no joint faster than cost_speed x its limit
            qd_null /= np.maximum(_max(np.abs(qd_null) * self.cap_c, 0), 1.0)
            # largest alpha in [0, 1] with |qd_task + alpha qd_null| <= qd_max per joint
            a = (qd_max - np.sign(qd_null) * qd_task) / np.abs(qd_null)  # +inf where qd_null = 0
            alpha = np.minimum(np.maximum(_min(a, 0), 0.0), 1.0)
            qd = qd_task + alpha * qd_null
        else:
            qd = qd_task + qd_null
        ratio = _max(np.abs(qd) * self.inv_qd_max_c, 0)
        sat = np.greater(ratio, 1.0 + 1e-9, out=o[7])
        qd = np.divide(qd, np.maximum(ratio, 1.0), out=o[1])
        qn = q + dt * qd
        qc = np.minimum(np.maximum(qn, self.lo_c), self.hi_c, out=o[0])
        hit = _or(qc != qn, 0, out=o[6])
        ep = np.sqrt(_add(e_p * e_p, 0), out=o[2])
        if o[5] is not None:
            o[5][...] = h
            h = o[5]
        return qc, qd, ep, th, np.sqrt(det, out=o[4]), h, hit, sat
