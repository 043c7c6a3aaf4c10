"""The torch backends: eager (candidates first, few large ops: batched 4x4 products, Cholesky) and
compiled (candidates last, elementwise kernels fused by torch.compile / inductor on the CPU).

Eager torch pays per op, not per element: it wins over the NumPy backend from a few hundred
candidates on. Under torch.compile the batch-last form lets inductor vectorise every fused loop
across the candidates (with the batch first it vectorises across 3..7 entries with masked tails).
"""

from __future__ import annotations

import functools

import numpy as np
import torch

from lfd.kinematics import chain_kernel as ck
from lfd.kinematics.chain_kernel import LazyHessian
from lfd.kinematics.pmp_inputs import TargetsInS, first_target
from lfd.kinematics.pmp_law import LawConstants, joint_velocity, limit_and_step

f64 = torch.float64


def _t(x):
    return torch.as_tensor(np.asarray(x, float), dtype=f64)


@functools.cache
def _log_constants():
    """(diagonal, vee indices) into a flattened 3x3."""
    return torch.tensor([0, 4, 8]), torch.tensor([7, 2, 3]), torch.tensor([5, 6, 1])


def log_lean(R):
    """so3_log in few ops; rotations near pi (rare: far from the target) go through the full one."""
    from lfd.geometry.torch_so3 import so3_log

    diag, va, vb = _log_constants()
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


class _TorchOps:
    """Elementwise parts of the law's operations, torch (shared by both layouts)."""

    @staticmethod
    def row(i):
        return None

    @staticmethod
    def scale(x, s, out):
        return x * s

    @staticmethod
    def add_scaled(w, v, s, out):
        return w + s * v

    abs, sign = torch.abs, torch.sign

    @staticmethod
    def maximum(x, lo):
        return torch.clamp(x, min=lo)

    @staticmethod
    def minimum(x, hi):
        return torch.clamp(x, max=hi)

    @staticmethod
    def greater(x, t, out):
        return x > t

    @staticmethod
    def divide(x, y, out):
        return x / y

    @staticmethod
    def clamp(x, lo, hi, out):
        return torch.clamp(x, lo, hi)


class FirstOps(_TorchOps):
    """Candidates first: q (B, n), J and K (B, 6, n); batched matrix products."""

    @staticmethod
    def floor_dt(dt):
        return max(dt, 1e-12)

    @staticmethod
    def J_mul(J, x, out):
        return torch.matmul(J, x.unsqueeze(-1)).squeeze(-1)

    @staticmethod
    def K_mul(K, rows):
        return [torch.matmul(w.unsqueeze(1), K).squeeze(1) for w in rows]

    @staticmethod
    def Jt_mul(J, x):
        return torch.matmul(x.unsqueeze(1), J).squeeze(1)

    @staticmethod
    def joint_max(x):
        return x.amax(-1, keepdim=True)

    @staticmethod
    def joint_min(x):
        return x.amin(-1, keepdim=True)

    @staticmethod
    def joint_any(x, out):
        return x.any(-1)

    @staticmethod
    def flat(x):
        return x.squeeze(-1)


class LastOps(_TorchOps):
    """Candidates last: q (n, B), J and K (6, n, B); elementwise products and sums (they fuse)."""

    @staticmethod
    def floor_dt(dt):
        return torch.clamp(dt, min=1e-12)

    @staticmethod
    def J_mul(J, x, out):
        return (J * x.unsqueeze(0)).sum(1)

    @staticmethod
    def K_mul(K, rows):
        return [(K * w.unsqueeze(1)).sum(0) for w in rows]

    @staticmethod
    def Jt_mul(J, x):
        return (J * x.unsqueeze(1)).sum(0)

    @staticmethod
    def joint_max(x):
        return x.amax(0)

    @staticmethod
    def joint_min(x):
        return x.amin(0)

    @staticmethod
    def joint_any(x, out):
        return x.any(0)

    @staticmethod
    def flat(x):
        return x


class TorchEager:
    """The law on torch tensors, candidates first (:class:`lfd.kinematics.backend.Backend`)."""

    name = "torch"
    batch_last = False
    in_place = False

    def __init__(self, robot, cost, params):
        self.kin, self.cost, self.n = robot.kernel, cost, robot.n
        self.law = LawConstants.build(params, robot, column=_t, task=_t)
        self.ops = FirstOps()
        self.eps_I = 1e-12 * torch.eye(6, dtype=f64)

    @staticmethod
    def state(q):
        return _t(q).clone()

    @staticmethod
    def numpy_q(q):
        return q.numpy()

    @staticmethod
    def numpy_rows(x):
        return x.numpy()

    def gains(self, k_h):
        return _t(-k_h[:, None] * self.law.A.numpy())

    @staticmethod
    def first_target(inp):
        return first_target(inp, batch_last=False)

    @staticmethod
    def targets(inp):
        return TargetsInS(inp, batch_last=False)

    def hold_error(self, q, target, nkA):
        return self.step(q, *target, 0.0, nkA, 0.0)[2].numpy()

    def step(self, q, pG, RG, v, dt: float, nkA, ff: float, out=None):
        """q (B, n); targets in {S}: pG (B, 3), RG (B, 3, 3), twist v (B, 6); nkA (B, n)."""
        kin = self.kin
        R_E, p_E, z, o = kin.fk_lean(q)
        J = kin.jacobian_lean(z, o, p_E)
        L, _ = torch.linalg.cholesky_ex(torch.baddbmm(self.eps_I, J, J.transpose(1, 2)))
        K = torch.cholesky_solve(J, L)  # (J J^T)^-1 J
        logdet = 2.0 * torch.log(torch.diagonal(L, dim1=-2, dim2=-1)).sum(-1)
        cost = self.cost
        H = (kin.hessian(J) if cost.needs_full_hessian else LazyHessian(J)) if cost.needs_hessian else None
        h, g = cost.value_grad(q, J, H, K, logdet)
        e_p = pG - p_E
        r = log_lean(torch.matmul(R_E.transpose(1, 2), RG))
        e_r = torch.matmul(R_E, r.unsqueeze(-1)).squeeze(-1)
        e = torch.cat([e_p, e_r], -1)
        qd_task, qd_null = joint_velocity(self.law, self.ops, J, K, e, v, g, nkA, dt, ff)
        qn, qd, hit, sat = limit_and_step(self.law, self.ops, q, qd_task, qd_null, dt)
        ep = torch.linalg.vector_norm(e_p, dim=-1)
        er = torch.linalg.vector_norm(r, dim=-1)
        return qn, qd, ep, er, torch.exp(0.5 * logdet), h, hit, sat

    def evaluate(self, q, pG, RG, chunk: int = 4096):
        """err_pos, err_rot, manipulability, cost (N,) of the postures q (N, n) to targets in {S}."""
        outs = []
        for c0 in range(0, len(q), chunk):
            sl = slice(c0, c0 + chunk)
            N = len(q[sl])
            r = TorchEager.step(
                self,
                _t(q[sl]),
                _t(pG[sl]),
                _t(RG[sl]),
                torch.zeros(N, 6, dtype=f64),
                0.0,
                torch.zeros(N, self.n, dtype=f64),
                0.0,
            )
            outs.append([x.numpy() for x in r[2:6]])
        return tuple(np.concatenate([o[k] for o in outs]) for k in range(4))

    def fk(self, q):
        R_E, p_E, _, _ = self.kin.fk_lean(_t(q))
        return R_E.numpy(), p_E.numpy()


class TorchCompiled(TorchEager):
    """The law batch-last on torch tensors under torch.compile; targets and state as the NumPy
    backend's (zero-copy views). Held and in-between evaluations run on the eager parent."""

    name = "compiled"
    batch_last = True

    def __init__(self, robot, cost, params):
        super().__init__(robot, cost, params)
        self.law_last = LawConstants.build(
            params, robot, column=lambda x: _t(x)[:, None], task=lambda x: _t(x)[:, None]
        )
        self.ops_last = LastOps()
        self._fn = torch.compile(self._step_last, dynamic=True, fullgraph=True)
        self.warmed = False

    def _step_last(self, q, pG, RG, v, dt, nkA, ff: float):
        kin = self.kin
        R_E, p_E, z, o = ck.fk_batch_last(kin, q)
        J = ck.jacobian_batch_last(z, o, p_E)  # (6, n, B)
        A = [[(J[i] * J[j]).sum(0) for j in range(i + 1)] for i in range(6)]  # lower triangle of J J^T
        K, logdet = ck.spd_solve_logdet_batch_last(A, J)
        cost = self.cost
        if cost.needs_full_hessian:
            H = kin.hessian(J.permute(2, 0, 1))
        else:
            H = ck.LazyHessianBatchLast(J, K) if cost.needs_hessian else None
        Kf = H.K_first if isinstance(H, ck.LazyHessianBatchLast) else K.permute(2, 0, 1)
        h, g = cost.value_grad(q.transpose(0, 1), J.permute(2, 0, 1), H, Kf, logdet)
        e_p = pG - p_E
        r = ck.so3_log_batch_last((R_E.unsqueeze(2) * RG.unsqueeze(1)).sum(0))  # log(R_E^T RG)
        e = torch.cat([e_p, (R_E * r.unsqueeze(0)).sum(1)], 0)  # R_E r: the error in {S}
        qd_task, qd_null = joint_velocity(self.law_last, self.ops_last, J, K, e, v, g.transpose(0, 1), nkA, dt, ff)
        qn, qd, hit, sat = limit_and_step(self.law_last, self.ops_last, q, qd_task, qd_null, dt)
        ep = torch.sqrt((e_p * e_p).sum(0))
        er = torch.sqrt((r * r).sum(0))
        return qn, qd, ep, er, torch.exp(0.5 * logdet), h, hit, sat

    @staticmethod
    def state(q):
        return torch.from_numpy(np.ascontiguousarray(np.asarray(q, float).T))

    @staticmethod
    def numpy_q(q):
        return np.ascontiguousarray(q.numpy().T)

    def gains(self, k_h):
        return torch.from_numpy(np.ascontiguousarray((-k_h[:, None] * self.law.A.numpy()).T))

    @staticmethod
    def first_target(inp):
        return tuple(torch.from_numpy(x) for x in first_target(inp, batch_last=True))

    @staticmethod
    def targets(inp):
        return _AsTorch(TargetsInS(inp, batch_last=True))

    def step(self, q, pG, RG, v, dt: float, nkA, ff: float, out=None):
        return self._fn(q, pG, RG, v, torch.tensor(dt, dtype=f64), nkA, float(ff))

    def warm(self, B: int) -> None:
        """Compile now, once (raises what inductor raises): a step on B candidates."""
        if self.warmed:
            return
        q = torch.zeros(self.n, B, dtype=f64)
        pG = torch.zeros(3, B, dtype=f64)
        RG = torch.eye(3, dtype=f64)[..., None].expand(3, 3, B).contiguous()
        z6, zn = torch.zeros(6, B, dtype=f64), torch.zeros(self.n, B, dtype=f64)
        with torch.no_grad():
            for ff in (0.0, 1.0):
                self.step(q, pG, RG, z6, 0.01, zn, ff)
        self.warmed = True


class _AsTorch:
    """Batch-last NumPy targets as zero-copy torch views."""

    def __init__(self, tg):
        self.tg = tg

    def __getitem__(self, m):
        return tuple(torch.from_numpy(x) for x in self.tg[m])
