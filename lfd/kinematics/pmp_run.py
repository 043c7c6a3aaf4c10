"""The solver's loop, written once for every backend: the convergence phase on the first pose,
holding the unreachable candidates, and the tracking with one recorded row per reference sample."""

from __future__ import annotations

import math
import time

import numpy as np

from lfd.kinematics.pmp_inputs import SolveInputs
from lfd.kinematics.pmp_result import SolveResult


class _Recorder:
    """Per sample (the first substep's state): q, qd, err_pos, err_rot, manipulability, cost; limit
    hit and saturation per substep. A NumPy backend writes its rows in place (``out``), q with one
    row more (the next step's input); the others' rows are copied."""

    def __init__(self, backend, T: int, n: int, q):
        self.backend, self.in_place = backend, backend.in_place
        shape = tuple(q.shape)
        B = shape[-1] if backend.batch_last else shape[0]
        self.Q, self.QD = np.empty((T + 1,) + shape), np.empty((T,) + shape)
        self.rows = [np.empty((T, B)) for _ in range(4)]  # err_pos, err_rot, manipulability, cost
        self.HIT, self.SAT = np.empty((T * n, B), bool), np.empty((T * n, B), bool)
        self.scratch = (np.empty(shape),) + tuple(np.empty(B) for _ in range(4))
        if self.in_place:
            self.Q[0] = q

    def out(self, k: int, s: int, m: int):
        if not self.in_place:
            return None
        rows = (self.QD[k],) + tuple(r[k] for r in self.rows) if s == 0 else self.scratch
        return (self.Q[k + 1],) + rows + (self.HIT[m], self.SAT[m])

    def store(self, k: int, s: int, m: int, q, res):
        if self.in_place:
            return
        f = self.backend.numpy_rows
        if s == 0:
            self.Q[k], self.QD[k] = f(q), f(res[1])
            for r, x in zip(self.rows, res[2:6]):
                r[k] = f(x)
        self.HIT[m], self.SAT[m] = f(res[6]), f(res[7])

    def arrays(self, T: int):
        """q, qd (B, T, n); err_pos, err_rot, manipulability, cost (B, T); hit (B,); saturated count (B,)."""
        order = (2, 0, 1) if self.backend.batch_last else (1, 0, 2)
        Q, QD = (np.ascontiguousarray(X.transpose(order)) for X in (self.Q[:T], self.QD))
        rows = [np.ascontiguousarray(r.T) for r in self.rows]
        return Q, QD, rows, np.logical_or.reduce(self.HIT, 0), np.add.reduce(self.SAT, 0, dtype=float)


def convergence_steps(P, converged: bool) -> tuple[int, float]:
    conv_dt = P.gn_converge_dt if P.law == "gauss_newton" else P.converge_dt
    n_conv = int(math.ceil(P.converge_s / conv_dt - 1e-9)) if P.converge_s > 0 and not converged else 0
    return n_conv, conv_dt


def run(pick, evaluator, inp: SolveInputs, P) -> SolveResult:
    """Converge on the first pose, hold what stays unreachable, track the reference: the steps of
    ``pick(B)``, the backend for B candidates (the tracked ones alone when some are held)."""
    import torch

    t0 = time.perf_counter()
    backend = pick(inp.B)
    B, T, n = inp.B, inp.T, inp.substeps
    with torch.inference_mode(), np.errstate(divide="ignore"):
        q = backend.state(inp.q)
        tgt0 = backend.first_target(inp)
        nkA = backend.gains(inp.k_h)
        n_conv, conv_dt = convergence_steps(P, inp.converged)
        for _ in range(n_conv):
            q = backend.step(q, *tgt0, conv_dt, nkA, 0.0)[0]
        if P.law == "gauss_newton" and n_conv:
            # coarse null-space steps leave a second-order task error: two pure corrections
            no_cost = nkA - nkA
            for _ in range(2):
                q = backend.step(q, *tgt0, conv_dt, no_cost, 0.0)[0]
            n_conv += 2
        q0 = np.array(backend.numpy_q(q))
        if P.hold_unreachable > 0 and P.transient_s == 0 and n_conv:
            active = backend.hold_error(q, tgt0, nkA) <= P.hold_unreachable
            if not bool(active.all()):
                return run_held(pick, evaluator, inp, P, q0, active, n_conv, t0)
        rec = _Recorder(backend, T, n, q)
        targets = backend.targets(inp)
        ff = 1.0 if P.feedforward else 0.0
        dts = inp.DT.tolist()
        m = 0
        for k in range(T):
            for s in range(n):
                res = backend.step(q, *targets[m], dts[m], nkA, ff, rec.out(k, s, m))
                rec.store(k, s, m, q, res)
                q = res[0]
                m += 1
        solve_s = time.perf_counter() - t0
        Q, QD, (EP, ER, MN, HC), hit, sat = rec.arrays(T)
        if n_conv:
            ep0, er0 = (
                np.array(backend.numpy_rows(x)) for x in backend.step(backend.state(q0), *tgt0, 0.0, nkA, 0.0)[2:4]
            )
        else:
            ep0, er0 = EP[:, 0], ER[:, 0]
    return SolveResult(
        t=inp.t,
        q=Q,
        qd=QD,
        err_pos=EP,
        err_rot=ER,
        manipulability=MN,
        cost=HC,
        limit_hit=hit,
        vel_saturated=sat / (T * n),
        q0=q0,
        converge_err_pos=ep0,
        converge_err_rot=er0,
        robot_steps=B * (n_conv + T * n),
        solve_s=solve_s,
    )


def run_held(pick, evaluator, inp: SolveInputs, P, q0, active, n_conv: int, t0: float) -> SolveResult:
    """Track the ``active`` candidates only; the others hold q0 (errors of holding still, qd = 0)."""
    from lfd.kinematics.pmp_fill import held_errors

    B, T, n = inp.B, inp.T, inp.substeps
    ia, ih = np.nonzero(active)[0], np.nonzero(~active)[0]
    out = {"q": np.empty((B, T, q0.shape[1])), "qd": np.empty((B, T, q0.shape[1]))}
    out.update({k: np.empty((B, T)) for k in ("err_pos", "err_rot", "manipulability", "cost")})
    out["qd"][ih] = 0.0
    hit, sat = np.zeros(B, bool), np.zeros(B)
    if len(ia):
        ib = ia.repeat(2) if pick(len(ia)).name == "compiled" and len(ia) == 1 else ia  # compiled: batches >= 2
        sub = run(pick, evaluator, inp.take(ib, q0[ib].copy()), P)
        for name in out:
            out[name][ia] = getattr(sub, name)[: len(ia)]
        hit[ia], sat[ia] = sub.limit_hit[: len(ia)], sub.vel_saturated[: len(ia)] * (T * n)
    # held: one evaluation at q0 (manipulability and cost depend on q only), then the error to every
    # sample's target (linear in the target)
    qh = q0[ih]
    pG0 = np.einsum("bij,j->bi", inp.R_SR[ih], inp.P[0, 0] if inp.per_candidate else inp.P[0]) + inp.t_SR[ih]
    RG0 = inp.R_SR[ih] @ (inp.R[0, 0] if inp.per_candidate else inp.R[0])
    _, _, mn, h = evaluator.evaluate(qh, pG0, RG0)
    R_E, p_E = evaluator.fk(qh)
    R_SRh, t_SRh = inp.R_SR[ih], inp.t_SR[ih]
    RE_R = np.swapaxes(R_SRh, 1, 2) @ R_E  # the tool in {R}
    pE_R = np.einsum("bji,bj->bi", R_SRh, p_E - t_SRh)
    # each held candidate against its own reference ((T, H, ...) -> (H, T, ...)) or the shared one
    if inp.per_candidate:
        Pr, Rr = np.swapaxes(inp.P[::n, ih], 0, 1), np.swapaxes(inp.R[::n, ih], 0, 1)
    else:
        Pr, Rr = inp.P[::n], inp.R[::n]
    out["err_pos"][ih], out["err_rot"][ih] = held_errors(RE_R, pE_R, Pr, Rr)
    out["q"][ih] = qh[:, None]
    out["manipulability"][ih], out["cost"][ih] = mn[:, None], h[:, None]
    return SolveResult(
        t=inp.t,
        **out,
        limit_hit=hit,
        vel_saturated=sat / (T * n),
        q0=q0,
        converge_err_pos=out["err_pos"][:, 0].copy(),
        converge_err_rot=out["err_rot"][:, 0].copy(),
        robot_steps=B * n_conv + len(ia) * T * n,
        solve_s=time.perf_counter() - t0,
        stats={"held": int(len(ih))},
    )
