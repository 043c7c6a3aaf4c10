"""The reproduction half of the TP-GMM (``lfd.stats.tpgmm_model``): each frame's Gaussian pose moved into
{R} by its new frame (the rotation block as a right perturbation through J_r), and the product of the
frame-wise Gaussians per time step in the tangent space at the current estimate, with the small
batched 3x3 / 4x4 inverses and SO(3) helpers it needs.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from lfd.geometry import so3_log

PRODUCT_ITERS = 50  # steps of the product on SO(3) at most: 2-4 for frames like the demonstrated ones, tens
# where far-extrapolated frames disagree by degrees (each step then gains about a factor 2)
LIN, ROT = [0, 1, 2, 6], [3, 4, 5]  # [p, d] and r within [p, r, d]
PRODUCT_TOL = 1e-5  # rad: the last rotation update (the error left is of its order, ~1e-3 deg)


@dataclass
class FrameGaussians:
    """Per frame and query time, a Gaussian pose: mean p (P, T, 3), R (P, T, 3, 3), d (P, T) and the
    covariance (P, T, 7, 7) of [p, delta, d] with R_true = R exp(delta), and its inverse ``prec``.
    In the frames' local coordinates (:meth:`lfd.stats.tpgmm_model.TPGMM.local_gmr`) or moved into {R}
    (:func:`move`)."""

    p: np.ndarray
    R: np.ndarray
    d: np.ndarray
    cov: np.ndarray | None
    prec: np.ndarray


def move(local: FrameGaussians, frames: np.ndarray, with_cov: bool = False) -> FrameGaussians:
    """The local Gaussians in {R} for frames (P, 4, 4): p = A p + b, R = A R, the position rows and
    columns of the precision (and, with ``with_cov``, the covariance) turned by A (a right perturbation
    of R is unchanged; the product needs only the precisions)."""
    A, b = frames[:, :3, :3], frames[:, :3, 3]
    Ab = A[:, None]
    p = np.einsum("pij,ptj->pti", A, local.p) + b[:, None]

    def turn(S):
        S = S.copy()
        S[..., :3, :] = Ab @ S[..., :3, :]
        S[..., :, :3] = S[..., :, :3] @ np.swapaxes(Ab, -1, -2)
        return S

    return FrameGaussians(p, Ab @ local.R, local.d, turn(local.cov) if with_cov else None, turn(local.prec))


def _hat_and_square(e: np.ndarray):
    """hat(e) and hat(e)^2 = e e^T - |e|^2 I for (..., 3), and |e|^2, without a generic stack."""
    K = np.zeros(e.shape + (3,))
    K[..., 0, 1], K[..., 0, 2], K[..., 1, 2] = -e[..., 2], e[..., 1], -e[..., 0]
    K[..., 1, 0], K[..., 2, 0], K[..., 2, 1] = e[..., 2], -e[..., 1], e[..., 0]
    th2 = np.einsum("...i,...i->...", e, e)
    K2 = e[..., :, None] * e[..., None, :]
    K2[..., [0, 1, 2], [0, 1, 2]] -= th2[..., None]
    return K, K2, th2


def _exp_and_jr(e: np.ndarray, jr: bool):
    """exp(e) (Rodrigues) or J_r(e) = I - (1 - cos)/th^2 hat(e) + (th - sin)/th^3 hat(e)^2, Taylor-safe near 0."""
    K, K2, th2 = _hat_and_square(e)
    th = np.sqrt(th2)
    small = th < 1e-4
    ths = np.where(small, 1.0, th)
    a = np.where(small, 0.5 - th2 / 24.0, (1.0 - np.cos(ths)) / (ths * ths))
    if jr:
        b = np.where(small, 1.0 / 6.0 - th2 / 120.0, (ths - np.sin(ths)) / (ths**3))
        out = -a[..., None, None] * K + b[..., None, None] * K2
    else:
        b = np.where(small, 1.0 - th2 / 6.0, np.sin(ths) / ths)
        out = b[..., None, None] * K + a[..., None, None] * K2
    out[..., [0, 1, 2], [0, 1, 2]] += 1.0
    return out


def log_near_identity(M: np.ndarray) -> np.ndarray:
    """log of rotations (..., 3, 3) through atan2(|s|, c) (s = vee(M - M^T) / 2, c = (tr M - 1) / 2): a few
    element-wise operations, exact below 90 deg; the general so3_log takes the rest (near 180 deg)."""
    s = 0.5 * np.stack([M[..., 2, 1] - M[..., 1, 2], M[..., 0, 2] - M[..., 2, 0], M[..., 1, 0] - M[..., 0, 1]], -1)
    c = 0.5 * (M[..., 0, 0] + M[..., 1, 1] + M[..., 2, 2] - 1.0)
    sn = np.linalg.norm(s, axis=-1)
    theta = np.arctan2(sn, c)
    f = np.where(sn > 1e-8, theta / np.maximum(sn, 1e-300), 1.0 + sn * sn / 6.0)
    r = s * f[..., None]
    far = c < 0.0
    if far.any():
        r[far] = so3_log(M[far])
    return r


def product(g: FrameGaussians) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Product of the frame-wise Gaussians per time step (see the module doc): p, R, d, cov.

    Frame j's Gaussian, seen in the tangent space at x: mean [p_j, e_j = log(x^T R_j), d_j] and
    covariance G S_j G^T with G = blockdiag(I, J_r^-1(e_j), 1) (R_j exp(delta) = x exp(e_j + J_r^-1(e_j) delta)),
    so its precision is H^T S_j^-1 H with H = G^-1 = blockdiag(I, J_r(e_j), 1)."""
    # [p, d] (LIN) are linear and their precision block is the same at every step; only the rotation
    # (ROT) is re-linearised, so each step solves through the Schur complement of that fixed block
    S = g.prec[..., LIN + ROT, :]  # rows in the order [LIN, ROT]
    S_ll = S[..., :4, LIN]
    S_xr = S[..., ROT]  # (P, T, 7, 3): the [LIN, ROT] rows of the rotation columns
    m_l = np.concatenate([g.p, g.d[..., None]], -1)[..., None]  # (P, T, 4, 1)
    L_ll_inv = inv4_sym(S_ll.sum(0))  # (T, 4, 4)
    eta_l0 = (S_ll @ m_l).sum(0)  # (T, 4, 1)
    rl_m = np.swapaxes(S_xr[..., :4, :], -1, -2) @ m_l  # (P, T, 3, 1)
    x = g.R[0].copy()
    T = len(x)
    W, C_rr = np.empty((T, 4, 3)), np.empty((T, 3, 3))
    eta_l, mu_r = np.empty((T, 4, 1)), np.empty((T, 3, 1))
    act = np.arange(T)  # the time steps still moving: most settle a step before the last few
    for _ in range(PRODUCT_ITERS):
        k = slice(None) if len(act) == T else act
        xk = x[k]
        e = log_near_identity(np.swapaxes(xk, -1, -2)[None] @ g.R[:, k])[
            ..., None
        ]  # (P, n, 3, 1): frame means seen from x
        Jr = _exp_and_jr(e[..., 0], jr=True)
        JrT = np.swapaxes(Jr, -1, -2)
        xrJ = S_xr[:, k] @ Jr  # (P, n, 7, 3): [S_lr J; S_rr J]
        xrJe = xrJ @ e
        L_lr = xrJ[..., :4, :].sum(0)  # (n, 4, 3)
        L_rr = (JrT @ xrJ[..., 4:, :]).sum(0)
        eta_l[k] = eta_l0[k] + xrJe[..., :4, :].sum(0)
        eta_r = (JrT @ (rl_m[:, k] + xrJe[..., 4:, :])).sum(0)
        W[k] = L_ll_inv[k] @ L_lr
        C_rr[k] = inv3(L_rr - np.swapaxes(L_lr, -1, -2) @ W[k])  # the rotation block of Lam^-1
        m = C_rr[k] @ (eta_r - np.swapaxes(W[k], -1, -2) @ eta_l[k])
        mu_r[k] = m
        x[k] = xk @ _exp_and_jr(m[..., 0], jr=False)
        act = act[np.abs(m[..., 0]).max(-1) >= PRODUCT_TOL]
        if not act.size:
            break
    mu_l = L_ll_inv @ eta_l - W @ mu_r
    C = np.empty((T, 7, 7))
    C_lr = -W @ C_rr
    C[:, np.ix_(LIN, LIN)[0], np.ix_(LIN, LIN)[1]] = L_ll_inv - C_lr @ np.swapaxes(W, -1, -2)
    C[:, np.ix_(LIN, ROT)[0], np.ix_(LIN, ROT)[1]] = C_lr
    C[:, np.ix_(ROT, LIN)[0], np.ix_(ROT, LIN)[1]] = np.swapaxes(C_lr, -1, -2)
    C[:, np.ix_(ROT, ROT)[0], np.ix_(ROT, ROT)[1]] = C_rr
    return mu_l[:, :3, 0].copy(), x, mu_l[:, 3, 0].copy(), 0.5 * (C + np.swapaxes(C, -1, -2))


def inv4_sym(M: np.ndarray) -> np.ndarray:
    """Inverses of symmetric (..., 4, 4) [[A, b], [b^T, c]] through inv3(A) and the Schur complement."""
    Ai = inv3(M[..., :3, :3])
    b = M[..., :3, 3:]
    Aib = Ai @ b  # (..., 3, 1)
    s = M[..., 3:, 3:] - np.swapaxes(b, -1, -2) @ Aib  # (..., 1, 1)
    out = np.empty(M.shape)
    out[..., :3, :3] = Ai + (Aib @ np.swapaxes(Aib, -1, -2)) / s
    out[..., :3, 3:] = -Aib / s
    out[..., 3:, :3] = np.swapaxes(out[..., :3, 3:], -1, -2)
    out[..., 3:, 3:] = 1.0 / s
    return out


def inv3(A: np.ndarray) -> np.ndarray:
    """Inverses of (..., 3, 3) by cofactors (no per-matrix LAPACK call)."""
    a, b, c = A[..., 0, 0], A[..., 0, 1], A[..., 0, 2]
    d, e, f = A[..., 1, 0], A[..., 1, 1], A[..., 1, 2]
    g, h, i = A[..., 2, 0], A[..., 2, 1], A[..., 2, 2]
    co = np.empty(A.shape)
    co[..., 0, 0], co[..., 0, 1], co[..., 0, 2] = e * i - f * h, c * h - b * i, b * f - c * e
    co[..., 1, 0], co[..., 1, 1], co[..., 1, 2] = f * g - d * i, a * i - c * g, c * d - a * f
    co[..., 2, 0], co[..., 2, 1], co[..., 2, 2] = d * h - e * g, b * g - a * h, a * e - b * d
    det = a * co[..., 0, 0] + b * co[..., 1, 0] + c * co[..., 2, 0]
    return co / det[..., None, None]
