"""The NumPy backend: the PMP step on NumPy arrays with the candidates on the last axis.

At placement's batch sizes (tens to a few hundred candidates) an eager step costs mostly the fixed
price of each array call, so the step makes few calls, each on whole arrays: the candidates on the
last (contiguous) axis ("batch-last": q (n, B), J (6, n, B)), where an elementwise op or a
reduction over joints runs one long inner loop (batch-first, each of them loops over rows of 3 to 7).
Each link of the chain is one (3B, 4) x (4, 4) product for all candidates and the joint's rotation a
complex multiply; the Jacobian, the cross products of the manipulability gradient and the rotation
log's inputs are one product with a constant matrix each, the gradient's joint-wise prefix and suffix
sums one stacked product with triangular matrices. The 6x6 solve is a batched torch LAPACK call on
zero-copy column-major views (it beats NumPy's batched solve at these sizes).
"""

from __future__ import annotations

import numpy as np
import torch

from lfd.kinematics.pmp_inputs import TargetsInS, first_target
from lfd.kinematics.pmp_law import LawConstants, joint_velocity, limit_and_step

_EPS = 1e-12  # on the diagonal of J J^T, as the torch backends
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
        0: [(5, 1, 1), (4, 2, -1)],
        1: [(3, 2, 1), (5, 0, -1)],
        2: [(4, 0, 1), (3, 1, -1)],  # Kv x z
        3: [(1, 2, 1), (2, 1, -1), (4, 5, 1), (5, 4, -1)],  # Jv x Kv + z x Kw
        4: [(2, 0, 1), (0, 2, -1), (5, 3, 1), (3, 5, -1)],
        5: [(0, 1, 1), (1, 0, -1), (3, 4, 1), (4, 3, -1)],
    }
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
    lfd.kinematics.chain_kernel.FusedKinematics.hessian_contract), batch-last inside; K (B, 6, n) in,
    a (B, n) view out."""

    def __init__(self, JJ, tri):
        self.JJ, self.tri = JJ, tri  # JJ = [J; J[IA]] (24, n, B)

    def contract(self, K):
        JJ = self.JJ
        _, n, B = JJ.shape
        P = JJ[6:] * K.transpose(1, 2, 0).take(_IB, 0)  # the 18 (J row, K row) pairs' products
        C = (_SG @ P.reshape(18, n * B)).reshape(6, n, B)  # [Y; X] per joint
        return np.einsum("anb,anb->nb", JJ[:6], self.tri @ C).T  # (B, n) view


class NumpyOps:
    """The law's array operations, batch-last NumPy (see lfd.kinematics.pmp_law). The vectors that
    multiply K are written into rows of one buffer W2 (B, 2, 6): one batched product for both."""

    def __init__(self):
        self.W2 = None

    def bind(self, W2):
        self.W2 = W2

    def row(self, i):
        return self.W2[:, i].T

    @staticmethod
    def floor_dt(dt):
        return max(dt, 1e-12)

    @staticmethod
    def scale(x, s, out):
        return np.multiply(x, s, out=out)

    @staticmethod
    def add_scaled(w, v, s, out):
        return np.add(w, s * v, out=out)

    @staticmethod
    def J_mul(J, x, out):
        return np.einsum("anb,nb->ab", J, x, out=out)

    def K_mul(self, K, rows):
        if not rows:
            return []
        KW = np.matmul(self.W2[:, : len(rows)], K).transpose(1, 2, 0)  # (rows, n, B) view
        return list(KW)

    @staticmethod
    def Jt_mul(J, x):
        return np.einsum("anb,ab->nb", J, x)

    abs, sign, maximum, minimum = np.abs, np.sign, np.maximum, np.minimum

    @staticmethod
    def joint_max(x):
        return _max(x, 0)

    @staticmethod
    def joint_min(x):
        return _min(x, 0)

    @staticmethod
    def joint_any(x, out):
        return _or(x, 0, out=out)

    @staticmethod
    def greater(x, t, out):
        return np.greater(x, t, out=out)

    @staticmethod
    def divide(x, y, out):
        return np.divide(x, y, out=out)

    @staticmethod
    def clamp(x, lo, hi, out):
        return np.minimum(np.maximum(x, lo), hi, out=out)

    @staticmethod
    def flat(x):
        return x


class NumpyBackend:
    """The law of :mod:`lfd.kinematics.pmp_law` batch-last in NumPy (:class:`lfd.kinematics.backend.Backend`)."""

    name = "numpy"
    batch_last = True
    in_place = True

    def __init__(self, robot, cost, params):
        kin = robot.kernel
        self.n = n = kin.n
        self.E4 = np.ascontiguousarray(kin.E4.numpy())
        self.tri = _triangles(n)
        self.cost = cost
        self.full_hessian = cost.needs_full_hessian
        self.kin = kin
        self.law = LawConstants.build(params, robot, column=lambda x: x[:, None], task=lambda x: x[:, None])
        self.ops = NumpyOps()
        self.eps_I = _EPS * np.eye(6)
        O = (kin.Oc + kin.O1).numpy()  # the fixed transforms (joint i-1 -> joint i, before the rotation)
        self.O = [np.ascontiguousarray(O[i]) for i in range(n)]
        self.O0c = np.ascontiguousarray(O[0, :3, :2]).view(np.complex128)[:, 0]  # columns 0, 1 as x + iy
        self._buf = None

    # ------------------------------------------------------------------ layout
    @staticmethod
    def state(q):
        """(B, n) NumPy -> the step's q (n, B)."""
        return np.ascontiguousarray(np.asarray(q).T)

    @staticmethod
    def numpy_q(q):
        return np.ascontiguousarray(q.T)

    @staticmethod
    def numpy_rows(x):
        """A per-candidate output of the step as a NumPy (B, ...) array."""
        return x

    def gains(self, k_h):
        """-k_h A per candidate, (n, B)."""
        return np.ascontiguousarray((-k_h[:, None] * self.law.A[:, 0]).T)

    @staticmethod
    def first_target(inp):
        return first_target(inp, batch_last=True)

    @staticmethod
    def targets(inp):
        return TargetsInS(inp, batch_last=True)

    def hold_error(self, q, target, nkA):
        """|p_G - p_E| (B,) at q (the step's layout) to ``target``."""
        return np.linalg.norm(target[0].T - self.fk(self.numpy_q(q))[1], axis=-1)

    # ------------------------------------------------------------------ kinematics
    def _buffers(self, B):
        if self._buf is None or self._buf["B"] != B:
            n = self.n
            F = np.empty((n, B, 3, 4))  # the top 3 rows of the homogeneous frames ([0 0 0 1] below)
            F[0] = self.O[0][:3]  # columns 2, 3 of joint 0's frame are constant (set once)
            D1 = np.empty((4, n, B))
            D1[3] = 1.0
            self._buf = {
                "B": B,
                "F": F,
                "F2": [F[i].reshape(3 * B, 4) for i in range(n)],
                "D1": D1,
                "Fc": [F[i].view(np.complex128)[:, :, 0] for i in range(n)],
                "e": np.empty((6, B)),
                "W2": np.empty((B, 2, 6)),
                "JJ": np.empty((24, n, B)),
                "eq": np.empty((n, B, 1), np.complex128),
            }
        return self._buf

    def _chain(self, qT):
        """Joint frames F (n, B, 3, 4) and the tool pose T (B, 3, 4) in {S} for q (n, B) (the
        homogeneous matrices' top rows): column 2 of F[i] is joint i's axis, column 3 its origin (a
        rotation about z leaves both). Each link is one product with the fixed transform for all
        candidates at once (a (3B, 4) x (4, 4) matrix product), then the rotation about z on columns
        0 and 1 read as complex numbers x + iy: (x + iy) e^{-iq} = (cos q x + sin q y) + i (cos q y - sin q x)."""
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
        """(R_E (B,3,3), p_E (B,3)) in {S} for q (B, n) NumPy."""
        _, T = self._chain(np.ascontiguousarray(q.T))
        return T[:, :3, :3], T[:, :3, 3]

    # ------------------------------------------------------------------ the step
    def step(self, q, pG, RG, v, dt: float, nkA, ff: float, out=None):
        """q (n, B), pG (3, B), RG (3, 3, B), v (6, B), nkA (n, B); returns q_next, qd (n, B) and
        err_pos, err_rot, manipulability, cost, limit_hit, saturated (B,), written into ``out`` (8
        arrays of those shapes) when given (q_next's may be q's own). The caller ignores divisions
        by zero (``np.errstate(divide="ignore")``: a joint without cost term has no speed bound from it)."""
        o = out or (None,) * 8
        n, B = q.shape
        F, T = self._chain(q)
        buf = self._buffers(B)
        e, JJ = buf["e"], buf["JJ"]
        self.ops.bind(buf["W2"])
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
        K_bf = torch.linalg.lu_solve(LU, piv, torch.from_numpy(Jt).mT).numpy()  # (J J^T)^-1 J (B, 6, n)
        Jbf = Jt.transpose(0, 2, 1)  # (B, 6, n) view
        det = np.abs(_mul(LU.numpy().diagonal(0, 1, 2).T, 0))  # det(J J^T) (SPD: > 0)
        cost = self.cost
        if not cost.needs_hessian:
            H = None
        elif self.full_hessian:
            H = self.kin.hessian(torch.from_numpy(Jbf)).numpy()
        else:
            H = _Hessian(JJ, self.tri)
        h, g = cost.value_grad(q.T, Jbf, H, K_bf, np.log(det))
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
        qd_task, qd_null = joint_velocity(self.law, self.ops, J, K_bf, e, v, g.T, nkA, dt, ff)
        qc, qd, hit, sat = limit_and_step(self.law, self.ops, q, qd_task, qd_null, dt, (o[0], o[1], o[6], o[7]))
        ep = np.sqrt(_add(e_p * e_p, 0), out=o[2])
        if o[5] is not None:
            o[5][...] = h
            h = o[5]
        return qc, qd, ep, th, np.sqrt(det, out=o[4]), h, hit, sat

    def evaluate(self, q, pG, RG, chunk: int = 4096):
        """err_pos, err_rot, manipulability, cost (N,) of the postures q (N, n) to the targets
        pG (N, 3), RG (N, 3, 3) in {S}."""
        outs = []
        with np.errstate(divide="ignore", invalid="ignore"):
            for c0 in range(0, len(q), chunk):
                sl = slice(c0, c0 + chunk)
                N = len(q[sl])
                r = self.step(
                    self.state(q[sl]),
                    np.ascontiguousarray(pG[sl].T),
                    np.ascontiguousarray(RG[sl].transpose(1, 2, 0)),
                    np.zeros((6, N)),
                    0.0,
                    np.zeros((self.n, N)),
                    0.0,
                )
                outs.append([np.array(x) for x in r[2:6]])
        return tuple(np.concatenate([o[k] for o in outs]) for k in range(4))
