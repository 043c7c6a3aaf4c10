"""One solve's inputs as one typed object, and the substep targets in every candidate's {S}."""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from lfd.geometry.so3 import so3_exp, so3_log


@dataclass(frozen=True)
class SolveInputs:
    """What the solver's loops read, float64 NumPy. M = T x substeps substep targets in {R}: one
    reference for the batch (P (M, 3), R (M, 3, 3), TW (M, 6)) or one per candidate (P (M, B, 3),
    R (M, B, 3, 3), TW (M, B, 6))."""

    t: np.ndarray  # (T,) the step samples' times, s
    substeps: int  # Euler substeps per sample
    P: np.ndarray  # substep target positions in {R}, m
    R: np.ndarray  # substep target rotations in {R}
    TW: np.ndarray  # reference twist in {R} [v; w], m/s and rad/s
    DT: np.ndarray  # (M,) substep lengths, s
    R_SR: np.ndarray  # (B, 3, 3) {R} in every candidate's {S}
    t_SR: np.ndarray  # (B, 3) m
    k_h: np.ndarray  # (B,) cost gain per candidate
    q: np.ndarray  # (B, n) start posture, rad
    converged: bool = False  # q is already the convergence phase's result (skip it)

    @property
    def B(self) -> int:
        return self.R_SR.shape[0]

    @property
    def T(self) -> int:
        return len(self.t)

    @property
    def per_candidate(self) -> bool:
        return self.P.ndim == 3

    def take(self, i: np.ndarray, q: np.ndarray) -> SolveInputs:
        """The candidates ``i`` only, starting converged from ``q``."""
        per = self.per_candidate
        sel = (lambda X: X[:, i]) if per else (lambda X: X)
        return replace(
            self,
            P=sel(self.P),
            R=sel(self.R),
            TW=sel(self.TW),
            R_SR=self.R_SR[i],
            t_SR=self.t_SR[i],
            k_h=self.k_h[i],
            q=q,
            converged=True,
        )


def interp_reference(t, p, R, substeps):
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


def first_target(inp: SolveInputs, batch_last: bool):
    """The first reference pose in every {S} and a zero twist (the convergence phase's target), in the
    layout of :class:`TargetsInS` (a shared reference: three small products, once)."""
    if inp.per_candidate:
        pG0, RG0, _ = TargetsInS(inp, batch_last, stop=1)[0]
    elif batch_last:
        pG0 = np.ascontiguousarray((inp.R_SR @ inp.P[0] + inp.t_SR).T)  # (3, B)
        RG0 = np.ascontiguousarray((inp.R_SR @ inp.R[0]).transpose(1, 2, 0))  # (3, 3, B)
    else:
        import torch

        R_SR, t_SR = torch.from_numpy(inp.R_SR), torch.from_numpy(inp.t_SR)
        pG0 = torch.matmul(R_SR, torch.from_numpy(inp.P[0])) + t_SR
        RG0 = torch.matmul(R_SR, torch.from_numpy(inp.R[0]))
        return pG0, RG0, torch.zeros(inp.B, 6, dtype=torch.float64)
    return pG0, RG0, np.zeros((6, inp.B))


class TargetsInS:
    """Substep m's target in every candidate's {S} (pG, RG, twist), computed in chunks of samples
    with one batched product each (three small products per step cost more than the step's share).
    ``batch_last``: (3, B), (3, 3, B), (6, B) NumPy arrays; else (B, 3), (B, 3, 3), (B, 6) torch."""

    def __init__(self, inp: SolveInputs, batch_last: bool, start: int = 0, stop: int | None = None):
        self.inp, self.batch_last = inp, batch_last
        self.stop = len(inp.DT) if stop is None else stop
        self.start, self.cache = -1, None
        B = max(1, inp.B)
        # chunks that stay in the cache (batch-last, small batches) or <= ~150 MB of targets
        self.CHUNK = max(8, 2304 // B) if batch_last else max(1, min(256, 1_000_000 // B))

    def _last(self, sl):
        """One matrix product each with the stacked rotations R_SR (3B, 3)."""
        inp = self.inp
        P, Rm, TW = inp.P[sl], inp.R[sl], inp.TW[sl]
        M = len(P)
        if inp.per_candidate:  # each candidate its own targets: one einsum each
            R_SR, t_SR = inp.R_SR, inp.t_SR
            pG = np.ascontiguousarray(np.einsum("bij,mbj->mib", R_SR, P) + t_SR.T)
            RG = np.ascontiguousarray(np.einsum("bij,mbjk->mikb", R_SR, Rm))
            V = np.ascontiguousarray(np.einsum("bij,mbkj->mkib", R_SR, TW.reshape(M, -1, 2, 3))).reshape(M, 6, -1)
            return pG, RG, V
        R = inp.R_SR.reshape(-1, 3).T  # (3, 3B): [j; b, i]
        B = R.shape[1] // 3
        pG = np.ascontiguousarray((P @ R).reshape(M, B, 3).transpose(0, 2, 1) + inp.t_SR.T)
        RG = (Rm.transpose(0, 2, 1).reshape(3 * M, 3) @ R).reshape(M, 3, B, 3)
        RG = np.ascontiguousarray(RG.transpose(0, 3, 1, 2))
        V = np.ascontiguousarray((TW.reshape(2 * M, 3) @ R).reshape(M, 2, B, 3).transpose(0, 1, 3, 2)).reshape(M, 6, B)
        return pG, RG, V

    def _first(self, sl):
        import torch

        inp = self.inp
        R_SR, t_SR = torch.from_numpy(inp.R_SR), torch.from_numpy(inp.t_SR)
        P, Rm, TW = (torch.from_numpy(np.ascontiguousarray(X[sl])) for X in (inp.P, inp.R, inp.TW))
        M = len(P)
        if inp.per_candidate:
            pG = torch.einsum("bij,mbj->mbi", R_SR, P) + t_SR
            RG = torch.einsum("bij,mbjk->mbik", R_SR, Rm)
            V = torch.einsum("bij,mbkj->mbki", R_SR, TW.reshape(M, -1, 2, 3)).reshape(M, -1, 6)
        else:
            pG = torch.einsum("bij,mj->mbi", R_SR, P) + t_SR
            RG = torch.einsum("bij,mjk->mbik", R_SR, Rm)
            V = torch.einsum("bij,mkj->mbki", R_SR, TW.reshape(M, 2, 3)).reshape(M, -1, 6)
        return pG, RG, V

    def __getitem__(self, m):
        i = m - self.start
        if self.cache is None or not 0 <= i < self.CHUNK:
            self.start, i = m, 0
            sl = slice(m, min(m + self.CHUNK, self.stop))
            self.cache = self._last(sl) if self.batch_last else self._first(sl)
        pG, RG, V = self.cache
        return pG[i], RG[i], V[i]
