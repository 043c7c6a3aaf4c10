"""Hand-fused batched kinematics of a 7-revolute serial chain (float64 torch).

Everything is written as elementwise ops and small reductions over the chain's fixed transforms,
so that ``torch.compile`` (inductor, CPU) fuses a whole solver step into a few loops. The eager
path uses the ``*_lean`` kernels instead: the same numbers from a few large ops (batched 4x4
products, batched Cholesky, cumulative sums), since eager torch pays per op, not per element.

Notation, for q (B, n):
  z (B, 3, n)  joint axes in {S};  o (B, 3, n)  joint origins in {S};  R_E (B, 3, 3), p_E (B, 3)
  J (B, 6, n)  geometric Jacobian of {E} in {S}, rows [v; w] (linear first):
               Jv_i = z_i x (p_E - o_i),  Jw_i = z_i
  H (B, 6, n, n) kinematic Hessian, H[:, :, i, j] = dJ_i / dq_j:
               dJw_i/dq_j = z_j x z_i (j < i, else 0),  dJv_i/dq_j = z_min(i,j) x Jv_max(i,j)
"""

from __future__ import annotations

import numpy as np
import torch


def _cross(a: torch.Tensor, b: torch.Tensor, dim: int) -> torch.Tensor:
    """Cross product along ``dim`` written with index ops (torch.cross broadcasts poorly)."""
    a0, a1, a2 = a.unbind(dim)
    b0, b1, b2 = b.unbind(dim)
    return torch.stack([a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0], dim)


class FusedKinematics:
    """Constants of the chain and the batched kernels.

    ``origins`` (n, 4, 4): fixed transform from joint i-1's frame (after its rotation) to joint i's
    frame (before its rotation); ``T_last_E`` (4, 4): last joint frame -> tool {E}.
    """

    def __init__(self, origins: np.ndarray, T_last_E: np.ndarray):
        o = torch.as_tensor(np.asarray(origins, float), dtype=torch.float64)
        self.n = o.shape[0]
        self.O_R = o[:, :3, :3].contiguous()
        self.O_p = o[:, :3, 3].contiguous()
        E = torch.as_tensor(np.asarray(T_last_E, float), dtype=torch.float64)
        self.E_R = E[:3, :3].contiguous()
        self.E_p = E[:3, 3].contiguous()
        i = torch.arange(self.n)
        self.lower = (i[None, :] < i[:, None]).to(torch.float64)  # [i, j] = 1 where j < i
        # O_i Rz(q_i) = cos(q_i) Oc_i + sin(q_i) Os_i + O1_i (4x4, homogeneous)
        O = np.asarray(origins, float)
        Sc, Ss, S1 = np.diag([1.0, 1, 0, 0]), np.zeros((4, 4)), np.diag([0.0, 0, 1, 1])
        Ss[0, 1], Ss[1, 0] = -1.0, 1.0
        self.Oc, self.Os, self.O1 = (torch.as_tensor(O @ M, dtype=torch.float64) for M in (Sc, Ss, S1))
        self.E4 = E.contiguous()
        # the fixed transforms' nonzero entries, per column (the batch-last FK skips the rest)
        self.sparse = (
            [_sparse(O[i, :3, :3]) for i in range(self.n)],
            [_sparse(O[i, :3, 3:])[0] for i in range(self.n)],
            _sparse(E[:3, :3].numpy()),
            _sparse(E[:3, 3:].numpy())[0],
        )

    # ---------------------------------------------------------------------------- kernels
    def fk(self, q: torch.Tensor):
        """(R_E (B,3,3), p_E (B,3), z (B,3,n), o (B,3,n))."""
        B = q.shape[0]
        c, s = torch.cos(q), torch.sin(q)
        R = None
        p = None
        zs, os_ = [], []
        for i in range(self.n):
            Oi, Pi = self.O_R[i], self.O_p[i]
            if R is None:  # base: identity
                p = Pi.expand(B, 3)
                x, y, z = (Oi[:, k].expand(B, 3) for k in range(3))
            else:
                p = p + (R * Pi).sum(-1)
                M = (R.unsqueeze(-1) * Oi).sum(-2)  # R @ O_i
                x, y, z = M[..., 0], M[..., 1], M[..., 2]
            ci, si = c[:, i : i + 1], s[:, i : i + 1]
            x, y = ci * x + si * y, ci * y - si * x  # R Rz(q_i)
            R = torch.stack([x, y, z], -1)
            zs.append(z)
            os_.append(p)
        p_E = p + (R * self.E_p).sum(-1)
        R_E = (R.unsqueeze(-1) * self.E_R).sum(-2)
        return R_E, p_E, torch.stack(zs, -1), torch.stack(os_, -1)

    @staticmethod
    def jacobian(z: torch.Tensor, o: torch.Tensor, p_E: torch.Tensor) -> torch.Tensor:
        Jv = _cross(z, p_E.unsqueeze(-1) - o, 1)
        return torch.cat([Jv, z], 1)

    def hessian(self, J: torch.Tensor) -> torch.Tensor:
        """H (B, 6, n, n), H[:, :, i, j] = dJ_i/dq_j, from J (its w rows are the axes)."""
        Jv, z = J[:, :3], J[:, 3:]
        zi, zj = z.unsqueeze(-1), z.unsqueeze(-2)  # (B,3,n,1) index i, (B,3,1,n) index j
        low = self.lower  # j < i
        Hw = _cross(zj.expand(-1, -1, self.n, -1), zi.expand(-1, -1, -1, self.n), 1) * low
        # j < i: z_j x Jv_i ; j >= i: z_i x Jv_j
        a = torch.where(low.bool(), zj, zi)  # z_min(i,j)
        b = torch.where(low.bool(), Jv.unsqueeze(-1), Jv.unsqueeze(-2))  # Jv_max(i,j)
        Hv = _cross(a, b, 1)
        return torch.cat([Hv, Hw], 1)

    # ------------------------------------------------------------------ eager (few large ops)
    def fk_lean(self, q: torch.Tensor):
        """(R_E, p_E, z, o) as :meth:`fk`, from 7 batched 4x4 products."""
        c, s = torch.cos(q)[..., None, None], torch.sin(q)[..., None, None]
        L = c * self.Oc + s * self.Os + self.O1  # (B, n, 4, 4) joint i-1 -> joint i, after its rotation
        T = [L[:, 0]]
        for i in range(1, self.n):
            T.append(torch.matmul(T[-1], L[:, i]))
        Ts = torch.stack(T, 2)  # (B, 4, n, 4): [row, joint, col]
        T_E = torch.matmul(T[-1], self.E4)
        return T_E[:, :3, :3], T_E[:, :3, 3], Ts[:, :3, :, 2], Ts[:, :3, :, 3]

    @staticmethod
    def jacobian_lean(z: torch.Tensor, o: torch.Tensor, p_E: torch.Tensor) -> torch.Tensor:
        return torch.cat([torch.linalg.cross(z, p_E.unsqueeze(-1) - o, dim=1), z], 1)

    @staticmethod
    def hessian_contract(J: torch.Tensor, K: torch.Tensor) -> torch.Tensor:
        """<K, dJ_j>_F for every j (B, n) without forming H, by the triple product identity:
        sum_i K_i . dJ_i/dq_j = z_j . sum_{i>j} (z_i x Kw_i + Jv_i x Kv_i) + Jv_j . sum_{i<=j} Kv_i x z_i."""
        Jv, z, Kv, Kw = J[:, :3], J[:, 3:], K[:, :3], K[:, 3:]
        X = torch.linalg.cross(z, Kw, dim=1) + torch.linalg.cross(Jv, Kv, dim=1)
        after = X.sum(-1, keepdim=True) - X.cumsum(-1)  # sum over i > j
        upto = torch.linalg.cross(Kv, z, dim=1).cumsum(-1)  # sum over i <= j
        return (z * after + Jv * upto).sum(1)

    def fk_matrix(self, q: torch.Tensor) -> torch.Tensor:
        R_E, p_E, _, _ = self.fk(q)
        T = torch.zeros(q.shape[0], 4, 4, dtype=q.dtype, device=q.device)
        T[:, :3, :3] = R_E
        T[:, :3, 3] = p_E
        T[:, 3, 3] = 1.0
        return T


class LazyHessian:
    """Stands for H (B, 6, n, n) where only its contraction with K is needed (eager path)."""

    def __init__(self, J: torch.Tensor):
        self.J = J

    def contract(self, K: torch.Tensor) -> torch.Tensor:
        return FusedKinematics.hessian_contract(self.J, K)


# -------------------------------------------------------------------------------- small SPD solve
def spd_solve_logdet(A: torch.Tensor, Bm: torch.Tensor, unrolled: bool = False, eps: float = 1e-12):
    """X = A^-1 Bm and log det A for SPD A (B, m, m); Bm (B, m, k).

    ``unrolled=True`` writes the Cholesky factorisation and both substitutions as elementwise
    ops (fuses under torch.compile); otherwise torch.linalg (fast in eager). A tiny ``eps`` on the
    diagonal keeps a singular A finite (log det -> about m log eps).
    """
    m = A.shape[-1]
    if not unrolled:
        eye = torch.eye(m, dtype=A.dtype, device=A.device)
        L, _ = torch.linalg.cholesky_ex(A + eps * eye)
        X = torch.cholesky_solve(Bm, L)
        logdet = 2.0 * torch.log(torch.diagonal(L, dim1=-2, dim2=-1)).sum(-1)
        return X, logdet
    # the same unrolled Cholesky as the batch-last kernel, on views with the batch moved last
    X, logdet = spd_solve_logdet_batch_last(A.permute(1, 2, 0), Bm.permute(1, 2, 0), eps)
    return X.permute(2, 0, 1), logdet


# --------------------------------------------------------------- batch-last (compiled step)
# The compiled step keeps the batch as the LAST (contiguous) axis: (3, B), (3, 3, B), (6, n, B).
# Inductor then vectorises every fused loop across candidates; with the batch first it vectorises
# across the 3..7 entries of a small axis with masked tails instead, and runs the batch as a scalar
# outer loop. Cumulative sums are unrolled over the n joints (inductor's CPU cumsum does not fuse).


def _cross0(a: torch.Tensor, b: torch.Tensor) -> torch.Tensor:
    return _cross(a, b, 0)


def _lin(terms, cols):
    """sum_k a_k cols[k] over the (k, a_k) in ``terms``, without multiplying by 1 or adding 0."""
    out = None
    for k, a in terms:
        t = cols[k] if a == 1.0 else -cols[k] if a == -1.0 else a * cols[k]
        out = t if out is None else out + t
    return out


def _sparse(M: np.ndarray, tol: float = 1e-15) -> list[list[tuple[int, float]]]:
    """Per column c of M (3, m): its nonzero (row, value) pairs. Entries within ``tol`` of 0 or of
    +-1 (the URDF's cos(pi/2) ~ 6e-17 and 1 - 1e-16) count as 0 or +-1: the chain's fixed rotations are
    signed permutations here, so R @ O_i is a few sign flips instead of 27 products."""
    out = []
    for c in range(M.shape[1]):
        col = []
        for k in range(M.shape[0]):
            v = float(M[k, c])
            if abs(v) <= tol:
                continue
            col.append((k, 1.0 if abs(v - 1) <= tol else -1.0 if abs(v + 1) <= tol else v))
        out.append(col)
    return out


def fk_batch_last(kin: FusedKinematics, qT: torch.Tensor):
    """qT (n, B) -> R_E (3, 3, B), p_E (3, B), z (3, n, B), o (3, n, B): the products of
    :meth:`FusedKinematics.fk` on columns (3, B) of R, with the fixed transforms' zeros and ones
    left out (equal to the dense products to ~1e-16)."""
    O_R, O_p, E_R, E_p = kin.sparse
    B = qT.shape[1]
    c, s = torch.cos(qT), torch.sin(qT)
    cols = p = None
    zs, os_ = [], []
    for i in range(kin.n):
        if cols is None:  # base: identity
            p = kin.O_p[0][:, None].expand(3, B)
            x, y, z = (kin.O_R[0][:, k, None].expand(3, B) for k in range(3))
        else:
            dp = _lin(O_p[i], cols)
            p = p if dp is None else p + dp
            x, y, z = (_lin(O_R[i][k], cols) for k in range(3))  # columns of R @ O_i
        ci, si = c[i], s[i]
        x, y = ci * x + si * y, ci * y - si * x  # R Rz(q_i)
        cols = (x, y, z)
        zs.append(z)
        os_.append(p)
    dp = _lin(E_p, cols)
    p_E = p if dp is None else p + dp
    R_E = torch.stack([_lin(E_R[k], cols) for k in range(3)], 1)
    return R_E, p_E, torch.stack(zs, 1), torch.stack(os_, 1)


def jacobian_batch_last(z: torch.Tensor, o: torch.Tensor, p_E: torch.Tensor) -> torch.Tensor:
    """J (6, n, B), rows [v; w]."""
    return torch.cat([_cross0(z, p_E.unsqueeze(1) - o), z], 0)


def hessian_contract_batch_last(J: torch.Tensor, K: torch.Tensor) -> torch.Tensor:
    """<K, dJ_j>_F (n, B): :meth:`FusedKinematics.hessian_contract` with the batch last."""
    Jv, z, Kv, Kw = J[:3], J[3:], K[:3], K[3:]
    n = J.shape[1]
    X = _cross0(z, Kw) + _cross0(Jv, Kv)  # (3, n, B)
    Y = _cross0(Kv, z)
    after, upto = [None] * n, [None] * n
    acc = torch.zeros_like(X[:, 0])
    for j in reversed(range(n)):  # sum over i > j
        after[j] = acc
        acc = acc + X[:, j]
    acc = None
    for j in range(n):  # sum over i <= j
        acc = Y[:, j] if acc is None else acc + Y[:, j]
        upto[j] = acc
    return (z * torch.stack(after, 1) + Jv * torch.stack(upto, 1)).sum(0)


class LazyHessianBatchLast:
    """Stands for H where a cost only contracts it with K; holds the batch-last J and K, and hands
    the cost batch-first views (B, n)."""

    def __init__(self, J: torch.Tensor, K: torch.Tensor):
        self.J, self.K = J, K
        self.K_first = K.permute(2, 0, 1)

    def contract(self, K: torch.Tensor) -> torch.Tensor:
        Kb = self.K if K is self.K_first else K.permute(1, 2, 0)
        return hessian_contract_batch_last(self.J, Kb).transpose(0, 1)


def spd_solve_logdet_batch_last(A, Bm: torch.Tensor, eps: float = 1e-12):
    """X = A^-1 Bm and log det A for SPD A (m, m, B), or its lower triangle as nested lists of (B,)
    (``A[i][j]``, j <= i: all it reads); Bm (m, k, B): the unrolled Cholesky of
    :func:`spd_solve_logdet` with the batch last."""
    m = len(A)
    L = [[None] * m for _ in range(m)]
    for j in range(m):
        s = A[j][j] + eps
        for k in range(j):
            s = s - L[j][k] * L[j][k]
        d = torch.sqrt(torch.clamp(s, min=1e-300))
        L[j][j] = d
        inv = 1.0 / d
        for i in range(j + 1, m):
            t = A[i][j]
            for k in range(j):
                t = t - L[i][k] * L[j][k]
            L[i][j] = t * inv
    y = []
    for i in range(m):
        t = Bm[i]
        for k in range(i):
            t = t - L[i][k] * y[k]
        y.append(t / L[i][i])
    x = [None] * m
    for i in reversed(range(m)):
        t = y[i]
        for k in range(i + 1, m):
            t = t - L[k][i] * x[k]
        x[i] = t / L[i][i]
    logdet = 2.0 * sum(torch.log(L[i][i]) for i in range(m))
    return torch.stack(x, 0), logdet


def so3_log_batch_last(R: torch.Tensor) -> torch.Tensor:
    """(3, 3, B) -> rotation vectors (3, B): lfd.geometry.torch_so3.so3_log with the batch last."""
    cos = ((R[0, 0] + R[1, 1] + R[2, 2] - 1.0) * 0.5).clamp(-1.0, 1.0)
    v = 0.5 * torch.stack([R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1]], 0)  # sin(th) axis
    sin = torch.sqrt((v * v).sum(0) + 1e-300)
    th = torch.atan2(sin, cos)
    small = th < 1e-6
    f = torch.where(small, 1.0 + th * th / 6.0, th / torch.where(small, 1.0, sin))
    r_gen = f * v
    # near pi: axis from the column k of S = (R + R^T)/2 - cos I with the largest diagonal
    d0, d1, d2 = R[0, 0] - cos, R[1, 1] - cos, R[2, 2] - cos
    k0 = (d0 >= d1) & (d0 >= d2)
    k1 = ~k0 & (d1 >= d2)
    S = 0.5 * (R + R.transpose(0, 1))
    col = torch.where(k0, S[:, 0], torch.where(k1, S[:, 1], S[:, 2]))
    e = torch.stack([k0, k1, ~k0 & ~k1], 0).to(R.dtype)
    col = col - cos * e
    a = col / torch.sqrt((col * col).sum(0) + 1e-300)
    sgn = torch.where((a * v).sum(0) < 0, -1.0, 1.0)
    return torch.where(th > 3.0, (sgn * th) * a, r_gen)
