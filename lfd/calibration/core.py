"""Calibration math: point-set registration of the base, joint-offset least squares, retargeting.

Model of the real robot: its encoders read ``q_m = q_true - dq`` (``Calibration.dq``: q_true =
q_measured + dq) and its base stands at ``T_R_S`` (unknown, close to the nominal one). Markers are
rigidly mounted on the base (positions ``P_S`` in {S}) and on the tool (positions ``P_E`` in {E});
a mocap system measures them in {R} with noise.

Kinematics are injected: ``fk(q) -> (N,4,4)`` tool poses in {S} and ``jac(q) -> (N,6,7)``, the
geometric Jacobian at the tool point in {S}, linear rows first (lfd.kinematics' convention), both
batched over the first axis, so the solver has no loop over poses.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from lfd.geometry import hat, se3_exp, se3_inv, so3_log

FK = Callable[[np.ndarray], np.ndarray]
JAC = Callable[[np.ndarray], np.ndarray]


def register_points(P_a: np.ndarray, P_b: np.ndarray, w: np.ndarray | None = None) -> np.ndarray:
    """Rigid T (4,4) minimising sum w |T P_a - P_b|^2 (Kabsch/Umeyama without scale)."""
    P_a, P_b = np.asarray(P_a, float), np.asarray(P_b, float)
    if P_a.shape != P_b.shape or P_a.ndim != 2 or P_a.shape[1] != 3 or P_a.shape[0] < 3:
        raise ValueError(f"register_points: expected two (M>=3, 3) arrays, got {P_a.shape} and {P_b.shape}")
    w = np.ones(len(P_a)) if w is None else np.asarray(w, float)
    w = w / w.sum()
    ca, cb = w @ P_a, w @ P_b
    H = ((P_a - ca) * w[:, None]).T @ (P_b - cb)
    U, _, Vt = np.linalg.svd(H)
    S = np.diag([1.0, 1.0, np.sign(np.linalg.det(Vt.T @ U.T))])
    R = Vt.T @ S @ U.T
    T = np.eye(4)
    T[:3, :3] = R
    T[:3, 3] = cb - R @ ca
    return T


def tool_points(fk: FK, q: np.ndarray, P_E: np.ndarray, T_R_S: np.ndarray) -> np.ndarray:
    """Tool marker positions in {R}: (N, M, 3) for joints q (N, 7)."""
    T_S_E = fk(q)
    x_S = np.einsum("nij,mj->nmi", T_S_E[:, :3, :3], P_E) + T_S_E[:, None, :3, 3]
    return x_S @ T_R_S[:3, :3].T + T_R_S[:3, 3]


@dataclass
class OffsetFit:
    dq: np.ndarray  # (7,)
    T_R_S: np.ndarray  # (4, 4)
    rms_before_m: float  # tool marker residual RMS at the initial guess
    rms_after_m: float
    iterations: int
    dq_std: np.ndarray  # (7,) 1-sigma from the Gauss-Newton covariance (residual-scaled)


def fit_joint_offsets(
    fk: FK,
    jac: JAC,
    q_m: np.ndarray,
    X_tool: np.ndarray,
    P_E: np.ndarray,
    T_R_S0: np.ndarray,
    P_S: np.ndarray | None = None,
    X_base: np.ndarray | None = None,
    refine_base: bool = True,
    iters: int = 20,
    tol: float = 1e-10,
    damping: float = 1e-9,
    joints: np.ndarray | None = None,
) -> OffsetFit:
    """Levenberg-Marquardt for dq (and a left correction of the base pose) from marker positions.

    q_m (N,7) measured joints; X_tool (N,M,3) tool markers measured in {R}; P_E (M,3) their
    positions in {E}; T_R_S0 the base guess (e.g. from the base markers). With ``refine_base``
    the base is refined jointly using the base markers P_S (K,3) measured at X_base (K,3);
    without base markers, only dq is estimated (joint 1 offset and base yaw are not separable
    from tool data alone). ``joints`` (n,) bool: the offsets identified (None = all; the others stay 0).
    """
    q_m = np.asarray(q_m, float)
    X_tool = np.asarray(X_tool, float)
    N, M = X_tool.shape[:2]
    use_base = refine_base and P_S is not None and X_base is not None
    n = q_m.shape[1]
    idx = np.flatnonzero(np.ones(n, bool) if joints is None else np.asarray(joints, bool))
    k = len(idx)
    n_par = k + (6 if use_base else 0)
    dq = np.zeros(n)
    T = np.asarray(T_R_S0, float).copy()

    def residual(dq, T):
        r_tool = (X_tool - tool_points(fk, q_m + dq, P_E, T)).reshape(-1)
        if not use_base:
            return r_tool, r_tool
        y = P_S @ T[:3, :3].T + T[:3, 3]
        return np.concatenate([r_tool, (X_base - y).reshape(-1)]), r_tool

    r, r_tool = residual(dq, T)
    rms0 = float(np.sqrt(np.mean(r_tool**2)))
    lam = 1e-3
    it = 0
    for it in range(1, iters + 1):  # noqa: B007 (the count is reported after the loop)
        q = q_m + dq
        T_S_E = fk(q)
        J = jac(q)  # (N, 6, n) in {S}
        R_RS = T[:3, :3]
        a_S = np.einsum("nij,mj->nmi", T_S_E[:, :3, :3], P_E)  # (N, M, 3) lever arms in {S}
        # d x_S = (Jv - hat(a) Jw) d dq ; rotate to {R}
        Jp = J[:, None, :3, :] - np.einsum("nmij,njk->nmik", hat(a_S), J[:, 3:, :])  # (N, M, 3, n)
        A_q = np.einsum("ij,nmjk->nmik", R_RS, Jp).reshape(N * M * 3, n)[:, idx]
        if use_base:
            x_R = tool_points(fk, q, P_E, T).reshape(-1, 3)
            y = P_S @ R_RS.T + T[:3, 3]
            pts = np.concatenate([x_R, y])
            A_b = np.concatenate([np.broadcast_to(np.eye(3), (len(pts), 3, 3)), -hat(pts)], axis=2).reshape(-1, 6)
            A = np.zeros((len(r), n_par))
            A[: N * M * 3, :k] = A_q
            A[:, k:] = A_b
        else:
            A = A_q
        H = A.T @ A
        g = A.T @ r
        cost = r @ r
        while True:
            step = np.linalg.solve(H + (lam * np.diag(np.diag(H)) + damping * np.eye(n_par)), g)
            dq_new = dq.copy()
            dq_new[idx] += step[:k]
            T_new = se3_exp(step[k:]) @ T if use_base else T
            r_new, r_tool_new = residual(dq_new, T_new)
            if r_new @ r_new <= cost or lam > 1e8:
                break
            lam *= 10.0
        lam = max(lam / 10.0, 1e-9)
        dq, T, r, r_tool = dq_new, T_new, r_new, r_tool_new
        if np.max(np.abs(step)) < tol:
            break
    dof = max(len(r) - n_par, 1)
    s2 = (r @ r) / dof
    try:
        cov = np.linalg.inv(A.T @ A) * s2
        dq_std = np.zeros(n)
        dq_std[idx] = np.sqrt(np.clip(np.diag(cov)[:k], 0, None))
    except np.linalg.LinAlgError:
        dq_std = np.full(n, np.nan)
    return OffsetFit(dq, T, rms0, float(np.sqrt(np.mean(r_tool**2))), it, dq_std)


def retarget(
    fk: FK,
    jac: JAC,
    q: np.ndarray,
    T_from: np.ndarray,
    T_to: np.ndarray,
    iters: int = 5,
    damping: float = 1e-6,
) -> tuple[np.ndarray, np.ndarray]:
    """Joint trajectory that keeps the tool poses of q (T,7) in {R} when the base moves.

    Tool targets T_R_E = T_from FK(q); solved for base T_to by batched damped Gauss-Newton from q.
    Returns (q_new (T,7), final pose error norms (T,) [m + rad]).
    """
    q = np.asarray(q, float)
    T_target = se3_inv(T_to) @ T_from @ fk(q)  # tool targets in the new {S}
    qn = q.copy()
    err = np.zeros(len(q))
    for _ in range(iters):
        T_cur = fk(qn)
        e = np.empty((len(q), 6))
        e[:, :3] = T_target[:, :3, 3] - T_cur[:, :3, 3]
        e[:, 3:] = so3_log(T_target[:, :3, :3] @ np.swapaxes(T_cur[:, :3, :3], -1, -2))
        err = np.linalg.norm(e, axis=1)
        J = jac(qn)
        JJt = J @ np.swapaxes(J, -1, -2) + damping * np.eye(6)
        qn = qn + np.einsum("nji,nj->ni", J, np.linalg.solve(JJt, e[..., None])[..., 0])
    return qn, err
