"""Batched rigid-body fits of a marker model to labelled observations.

Shapes: ``Y`` (N, M, 3) observed marker positions in {W} (NaN = not seen), ``X`` (M, 3) the same
markers in the body frame, ``w`` (N, M) or (M,) weights (0 = ignore). A frame is solvable when it
has >= 3 weighted markers that are not collinear (``min_width`` m across the line).

* ``kabsch``: weighted closed-form SVD fit, every frame at once.
* ``gauss_newton``: damped Gauss-Newton (Levenberg) on SE(3), right-multiplicative update
  T <- T exp(delta) with the rotation updated through the exponential map, per-marker weights
  times optional Huber weights (IRLS), batched over frames; it starts from any initial poses
  (the filter passes the previous frame's pose: a warm start).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from lfd.geometry import hat, se3_exp, se3_from_Rp


@dataclass
class Fit:
    T: np.ndarray  # (N, 4, 4) body pose in {W}; identity where not ok
    ok: np.ndarray  # (N,) bool: solvable frame
    n_used: np.ndarray  # (N,) int markers with weight > 0
    residual: np.ndarray  # (N, M) m, |T x - y| per marker (NaN where unused)
    residual_rms: np.ndarray  # (N,) m over used markers (NaN where not ok)
    iterations: int = 0


def _weights(Y: np.ndarray, w) -> np.ndarray:
    N, M = Y.shape[:2]
    seen = np.all(np.isfinite(Y), axis=-1)
    ww = np.ones((N, M)) if w is None else np.broadcast_to(np.asarray(w, float), (N, M)).copy()
    return np.where(seen, ww, 0.0)


_SOLVABLE_CACHE: dict[tuple, np.ndarray] = {}


def _solvable_table(X: np.ndarray, min_width: float) -> np.ndarray | None:
    """Lookup table over the 2^M subsets of markers (bitmask) -> solvable; None if M is large."""
    M = len(X)
    if M > 12:
        return None
    key = (X.tobytes(), M, float(min_width))
    tab = _SOLVABLE_CACHE.get(key)
    if tab is None:
        tab = np.zeros(2**M, bool)
        for mask in range(2**M):
            sel = [m for m in range(M) if mask >> m & 1]
            if len(sel) >= 3:
                P = X[sel] - X[sel].mean(0)
                s = np.linalg.svd(P, compute_uv=False)
                tab[mask] = s[1] / np.sqrt(len(sel)) * np.sqrt(2) > min_width / 2
        if len(_SOLVABLE_CACHE) > 64:
            _SOLVABLE_CACHE.clear()
        _SOLVABLE_CACHE[key] = tab
    return tab


def solvable(X: np.ndarray, w: np.ndarray, min_width: float = 0.005) -> np.ndarray:
    """(N,) True where the weighted markers number >= 3 and are not collinear.

    "Collinear": the RMS distance of the used markers from their best-fit line is below
    ``min_width / 2``. Evaluated once per subset of the layout (a 2^M table), then looked up.
    """
    used = w > 0
    tab = _solvable_table(np.asarray(X, float), min_width)
    if tab is not None:
        bits = used.astype(np.int64) @ (1 << np.arange(used.shape[1], dtype=np.int64))
        return tab[bits]
    n = used.sum(-1)
    ws = used.astype(float)
    cnt = np.maximum(n, 1)[:, None]
    c = (ws @ X) / cnt
    D = (X[None] - c[:, None]) * ws[..., None]
    C = np.swapaxes(D, -1, -2) @ D / cnt[..., None]
    ev = np.linalg.eigvalsh(C)
    return (n >= 3) & (np.sqrt(np.maximum(ev[:, 1], 0)) * np.sqrt(2) > min_width / 2)


def residuals(T: np.ndarray, X: np.ndarray, Y: np.ndarray) -> np.ndarray:
    """(N, M) distances |T x_m - y_m| (NaN where y is NaN)."""
    P = X @ np.swapaxes(T[:, :3, :3], -1, -2) + T[:, None, :3, 3]
    return np.linalg.norm(P - Y, axis=-1)


def _summarise(T, ok, w, X, Y, iterations=0) -> Fit:
    ok = ok & np.isfinite(T).all(axis=(1, 2))  # an overflowed fit is no fit
    with np.errstate(over="ignore", invalid="ignore"):
        r = residuals(T, X, Y)
    used = (w > 0) & ok[:, None]
    r = np.where(used, r, np.nan)
    n_used = used.sum(-1)
    with np.errstate(over="ignore", invalid="ignore"):
        rms = np.sqrt(np.nansum(np.where(used, r * r, 0.0), -1) / np.maximum(n_used, 1))
    rms = np.where(ok, rms, np.nan)
    T = np.where(ok[:, None, None], T, np.eye(4))
    return Fit(T, ok, (w > 0).sum(-1), r, rms, iterations)


def kabsch(X, Y, w=None, min_width: float = 0.005) -> Fit:
    """Weighted Kabsch/Umeyama (no scale) for every frame at once: argmin sum w |R x + p - y|^2."""
    X = np.asarray(X, float)
    Y = np.asarray(Y, float)
    w = _weights(Y, w)
    ok = solvable(X, w, min_width)
    Yz = np.where(np.isfinite(Y), Y, 0.0)
    sw = np.maximum(w.sum(-1), 1e-300)[:, None]
    cx = (w @ X) / sw  # (N, 3)
    cy = (w[:, None, :] @ Yz)[:, 0] / sw
    A = (X[None] - cx[:, None]) * w[..., None]
    H = np.swapaxes(A, -1, -2) @ (Yz - cy[:, None])  # sum w x y^T
    bad = ~np.isfinite(H).all(axis=(1, 2)) | ~np.isfinite(cy).all(-1)  # overflow (absurd coordinates)
    if bad.any():
        H = np.where(bad[:, None, None], np.eye(3), H)
        cy = np.where(bad[:, None], 0.0, cy)
    U, _, Vt = np.linalg.svd(H)
    d = np.sign(np.linalg.det(np.swapaxes(Vt, -1, -2) @ np.swapaxes(U, -1, -2)))
    d = np.where(d == 0, 1.0, d)
    D = np.ones((Y.shape[0], 3))
    D[:, 2] = d
    R = np.swapaxes(Vt, -1, -2) @ (D[:, :, None] * np.swapaxes(U, -1, -2))
    p = cy - np.einsum("nij,nj->ni", R, cx)
    T = se3_from_Rp(R, p)
    if bad.any():
        T[bad] = np.nan  # not ok (see _summarise)
    return _summarise(T, ok, w, X, Y)


def gauss_newton(
    X,
    Y,
    T0,
    w=None,
    *,
    iterations: int = 10,
    damping: float = 1e-6,
    huber: float | None = None,
    tol: float = 1e-10,
    min_width: float = 0.005,
) -> Fit:
    """Damped Gauss-Newton on SE(3), batched over frames, from initial poses ``T0`` (N, 4, 4).

    Minimises sum_m w_m rho(|T x_m - y_m|) with rho quadratic, or Huber with threshold ``huber`` (m)
    through iteratively reweighted least squares. Each step solves
    (J^T W J + damping * diag(J^T W J)) delta = -J^T W e in the body frame and updates
    T <- T exp(delta). Frames stop iterating once |delta| < tol; at most ``iterations`` steps.
    """
    X = np.asarray(X, float)
    Y = np.asarray(Y, float)
    w0 = _weights(Y, w)
    ok = solvable(X, w0, min_width)
    T = np.array(T0, float, copy=True)
    Yz = np.where(np.isfinite(Y), Y, 0.0)
    active = ok.copy()
    it = 0
    Hx = hat(X)  # (M, 3, 3)
    XtX = np.einsum("mij,mik->mjk", Hx, Hx)  # hat(x)^T hat(x)
    for it in range(1, iterations + 1):
        idx = np.flatnonzero(active)
        if idx.size == 0:
            it -= 1
            break
        Ta = T[idx]
        R, p = Ta[:, :3, :3], Ta[:, :3, 3]
        # body-frame error e_m = R^T (R x + p - y) = x + R^T (p - y)
        with np.errstate(over="ignore", invalid="ignore"):
            e = X[None] + np.einsum("nji,nmj->nmi", R, p[:, None] - Yz[idx])
            r = np.linalg.norm(e, axis=-1)
        fin = np.isfinite(r)  # an overflowed residual carries no information: weight 0
        e = np.where(fin[..., None], e, 0.0)
        wa = np.where(fin, w0[idx], 0.0)
        if huber is not None:
            wa = wa * np.where(r > huber, huber / np.maximum(np.where(fin, r, 1.0), 1e-300), 1.0)
        # J_m = [I, -hat(x_m)]  (d e / d delta for T exp(delta))
        A = np.zeros((idx.size, 6, 6))
        sw = wa.sum(-1)
        A[:, :3, :3] = sw[:, None, None] * np.eye(3)
        Bx = -np.einsum("nm,mij->nij", wa, Hx)  # sum w (-hat x)
        A[:, :3, 3:] = Bx
        A[:, 3:, :3] = np.swapaxes(Bx, -1, -2)
        A[:, 3:, 3:] = np.einsum("nm,mij->nij", wa, XtX)
        g = np.zeros((idx.size, 6))
        g[:, :3] = np.einsum("nm,nmi->ni", wa, e)
        g[:, 3:] = np.einsum("nm,mji,nmj->ni", wa, -Hx, e)  # (-hat x)^T e
        dA = np.diagonal(A, axis1=1, axis2=2)
        A += (damping * dA + 1e-15)[:, :, None] * np.eye(6)  # Marquardt: damping * diag(J^T W J)
        delta = -np.linalg.solve(A, g[..., None])[..., 0]
        good = np.isfinite(delta).all(-1)
        delta = np.where(good[:, None], delta, 0.0)  # a failed step: keep the pose, stop the frame
        T[idx] = Ta @ se3_exp(delta)
        step = np.linalg.norm(delta, axis=-1)
        active[idx[(step < tol) | ~good]] = False
    return _summarise(T, ok, w0, X, Y, it)
