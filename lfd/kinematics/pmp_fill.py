"""The solver's results between its step samples (``gn_stride`` > 1), and the errors of held postures."""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from lfd.kinematics.pmp_result import SolveResult


def fill_between(evaluator, lo, hi, res: SolveResult, idx, t, reference, T_S_R) -> SolveResult:
    """The full-rate solution from the one at the step samples ``idx``: postures in between
    interpolated in time (a cubic through the 4 nearest step samples, clamped to the joint limits;
    linear with fewer than 4), the velocity the step's; errors,
    manipulability and cost evaluated at the interpolated postures in large batches (the eager
    torch kernels: the numbers of the reference step). Held candidates (a constant posture)
    take their manipulability and cost from the step samples."""
    import torch

    T, B = len(t), res.q.shape[0]
    per = isinstance(reference, (list, tuple))  # one reference per candidate
    seg = np.minimum(np.searchsorted(idx, np.arange(T), side="right") - 1, len(idx) - 2)
    a = (t - t[idx[seg]]) / (t[idx[seg + 1]] - t[idx[seg]])  # 0 at a step sample, 1 at the next
    mid = np.setdiff1d(np.arange(T), idx)
    out = {
        name: np.empty((B, T) + getattr(res, name).shape[2:])
        for name in ("q", "qd", "err_pos", "err_rot", "manipulability", "cost")
    }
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
        out["q"][:, mid] = np.clip(qm, lo, hi)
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
            qm = out["q"][np.ix_(rows, mid)].reshape(-1, res.q.shape[2])
            ep, er, mn, h = evaluator.evaluate(qm, pG.numpy(), RG.numpy())
            shape, cols = (len(rows), len(mid)), np.ix_(rows, mid)
            out["err_pos"][cols], out["err_rot"][cols] = ep.reshape(shape), er.reshape(shape)
            out["manipulability"][cols], out["cost"][cols] = mn.reshape(shape), h.reshape(shape)
        rows = np.nonzero(held)[0]
        if len(rows):  # one posture each: the tool pose in {R} once, then products with the reference
            R_E, p_E = evaluator.fk(res.q[rows, 0])
            T_R_S = np.linalg.inv(T_S_R[rows])
            RE_R = T_R_S[:, :3, :3] @ R_E  # (H, 3, 3)
            pE_R = np.einsum("bij,bj->bi", T_R_S[:, :3, :3], p_E) + T_R_S[:, :3, 3]
            cols = np.ix_(rows, mid)
            out["err_pos"][cols], out["err_rot"][cols] = held_errors(
                RE_R, pE_R, Pr_all[rows] if per else Pr_all, Rr_all[rows] if per else Rr_all
            )
    return replace(res, t=t, **out)


def held_errors(RE_R, pE_R, Pr, Rr, rows: int = 256):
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
        E = RE_R[r0 : r0 + rows]
        C = np.zeros((len(E), 4, 3, 3))  # coefficients on Rr[k, j]: 2 vee(M) and trace(M), M = E^T Rr
        for a, (i, j) in enumerate(((2, 1), (0, 2), (1, 0))):  # vee_a = (M_ij - M_ji) / 2
            C[:, a, :, j] += 0.5 * E[:, :, i]
            C[:, a, :, i] -= 0.5 * E[:, :, j]
        C[:, 3] = E
        # (einsum, not a BLAS product: on a shared CPU its threads cost more than they save here)
        V = (
            np.einsum("bak,bkt->bat", C.reshape(len(E), 4, 9), Rf[r0 : r0 + rows])
            if per
            else np.einsum("bak,kt->bat", C.reshape(len(E), 4, 9), Rf)
        )
        cos = np.clip((V[:, 3] - 1.0) * 0.5, -1.0, 1.0)
        er[r0 : r0 + rows] = np.arctan2(np.sqrt(np.einsum("bat,bat->bt", V[:, :3], V[:, :3])), cos)
        P = Pr[r0 : r0 + rows] if per else Pr[None]
        d2 = sum((P[..., k] - pE_R[r0 : r0 + rows, k, None]) ** 2 for k in range(3))
        ep[r0 : r0 + rows] = np.sqrt(d2)
    return ep, er
