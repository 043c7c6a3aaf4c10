"""Batched SO(3): hat/vee, exp/log, quaternions, projection, geodesic distance, slerp, Karcher mean.

Conventions (the same in all of lfd.geometry): rotations are ``(..., 3, 3)`` float64 matrices; rotation vectors
``(..., 3)`` (axis * angle, angle in [0, pi]); quaternions only at I/O, order named explicitly
(``"wxyz"`` = scalar first, as MuJoCo; ``"xyzw"`` = scalar last, as scipy). Every function is
batched over arbitrary leading dimensions and has no Python loop over samples.

Numerics: ``so3_log`` is accurate near 0 (Taylor series) and near pi (axis from the symmetric part
of R, sign from the antisymmetric part); the angle comes from ``atan2`` rather than ``arccos``.
"""

from __future__ import annotations

import numpy as np

_EPS_SMALL = 1e-4  # below this angle (rad) use Taylor series


def _f64(x) -> np.ndarray:
    return np.asarray(x, dtype=np.float64)


def hat(w) -> np.ndarray:
    """(..., 3) -> (..., 3, 3) skew-symmetric matrix with hat(w) @ v = w x v."""
    w = _f64(w)
    z = np.zeros(w.shape[:-1])
    x, y, zz = w[..., 0], w[..., 1], w[..., 2]
    return np.stack([np.stack([z, -zz, y], -1), np.stack([zz, z, -x], -1), np.stack([-y, x, z], -1)], -2)


def vee(W) -> np.ndarray:
    """(..., 3, 3) -> (..., 3); inverse of ``hat`` (uses the antisymmetric part)."""
    W = _f64(W)
    return 0.5 * np.stack([W[..., 2, 1] - W[..., 1, 2], W[..., 0, 2] - W[..., 2, 0], W[..., 1, 0] - W[..., 0, 1]], -1)


def _coeffs_AB(theta):
    """A = sin(t)/t, B = (1 - cos t)/t^2, stable at t -> 0."""
    small = theta < _EPS_SMALL
    t = np.where(small, 1.0, theta)
    t2 = theta * theta
    A = np.where(small, 1.0 - t2 / 6.0 + t2 * t2 / 120.0, np.sin(t) / t)
    B = np.where(small, 0.5 - t2 / 24.0 + t2 * t2 / 720.0, (1.0 - np.cos(t)) / (t * t))
    return A, B


def so3_exp(rotvec) -> np.ndarray:
    """Rotation vector (..., 3) -> rotation matrix (..., 3, 3) (Rodrigues)."""
    w = _f64(rotvec)
    theta = np.linalg.norm(w, axis=-1)
    A, B = _coeffs_AB(theta)
    K = hat(w)
    I = np.broadcast_to(np.eye(3), K.shape)
    return I + A[..., None, None] * K + B[..., None, None] * (K @ K)


def so3_angle(R) -> np.ndarray:
    """Rotation angle in [0, pi] of (..., 3, 3), via atan2 (accurate everywhere)."""
    R = _f64(R)
    c = 0.5 * (np.trace(R, axis1=-2, axis2=-1) - 1.0)
    s = np.linalg.norm(vee(R), axis=-1)
    return np.arctan2(s, c)


def so3_log(R) -> np.ndarray:
    """Rotation matrix (..., 3, 3) -> rotation vector (..., 3) with angle in [0, pi].

    Accurate near 0 (Taylor) and near pi (axis from the symmetric part). At exactly pi the sign of
    the axis is arbitrary (both are valid logs); we return the one whose largest component is >= 0.
    """
    R = _f64(R)
    v = vee(R)  # = sin(theta) * axis
    s = np.linalg.norm(v, axis=-1)
    c = 0.5 * (np.trace(R, axis1=-2, axis2=-1) - 1.0)
    theta = np.arctan2(s, c)

    # regime 1 (theta <= pi/2): axis * theta = v * theta / sin(theta)
    small = theta < _EPS_SMALL
    th_safe = np.where(small, 1.0, theta)
    s_safe = np.where(small, 1.0, np.where(s > 0, s, 1.0))
    k = np.where(small, 1.0 + theta * theta / 6.0 + 7.0 * theta**4 / 360.0, th_safe / s_safe)
    out_lo = v * k[..., None]

    # regime 2 (theta > pi/2): aa^T = (sym(R) - c I) / (1 - c), pick the best-conditioned column
    S = 0.5 * (R + np.swapaxes(R, -1, -2))
    one_c = np.maximum(1.0 - c, 1e-12)
    Bm = (S - c[..., None, None] * np.eye(3)) / one_c[..., None, None]
    diag = np.diagonal(Bm, axis1=-2, axis2=-1)
    i = np.argmax(diag, axis=-1)
    col = np.take_along_axis(Bm, i[..., None, None], axis=-1)[..., 0]  # (..., 3) = a * a_i
    a = col / np.maximum(np.linalg.norm(col, axis=-1, keepdims=True), 1e-300)
    sgn = np.sign(np.sum(a * v, axis=-1))
    # at (numerically) exactly pi there is no sign information: make the largest component >= 0
    sgn_default = np.sign(np.take_along_axis(a, i[..., None], axis=-1)[..., 0])
    sgn = np.where(sgn == 0, sgn_default, sgn)
    sgn = np.where(sgn == 0, 1.0, sgn)
    out_hi = a * (sgn * theta)[..., None]

    hi = theta > 0.5 * np.pi
    return np.where(hi[..., None], out_hi, out_lo)


def so3_left_jacobian(rotvec) -> np.ndarray:
    """Left Jacobian J_l(phi) of SO(3) (..., 3, 3): exp(phi + d) ~ exp(J_l d) exp(phi)."""
    w = _f64(rotvec)
    theta = np.linalg.norm(w, axis=-1)
    _, B = _coeffs_AB(theta)
    C = _coeff_C(theta)
    K = hat(w)
    I = np.broadcast_to(np.eye(3), K.shape)
    return I + B[..., None, None] * K + C[..., None, None] * (K @ K)


def so3_left_jacobian_inv(rotvec) -> np.ndarray:
    """Inverse of the left Jacobian (..., 3, 3); finite for angles < 2 pi."""
    w = _f64(rotvec)
    theta = np.linalg.norm(w, axis=-1)
    D = _coeff_D(theta)
    K = hat(w)
    I = np.broadcast_to(np.eye(3), K.shape)
    return I - 0.5 * K + D[..., None, None] * (K @ K)


def so3_right_jacobian(rotvec) -> np.ndarray:
    """Right Jacobian J_r(phi) = J_l(-phi): exp(phi + d) ~ exp(phi) exp(J_r d)."""
    return so3_left_jacobian(-_f64(rotvec))


def so3_right_jacobian_inv(rotvec) -> np.ndarray:
    return so3_left_jacobian_inv(-_f64(rotvec))


def _coeff_C(theta):
    """C = (t - sin t)/t^3."""
    small = theta < 1e-3
    t = np.where(small, 1.0, theta)
    t2 = theta * theta
    return np.where(small, 1.0 / 6.0 - t2 / 120.0 + t2 * t2 / 5040.0, (t - np.sin(t)) / t**3)


def _coeff_D(theta):
    """D = (1 - t sin t / (2 (1 - cos t))) / t^2 (coefficient of K^2 in J_l^-1)."""
    small = theta < 1e-3
    t = np.where(small, 1.0, theta)
    t2 = theta * theta
    val = (1.0 - t * np.sin(t) / (2.0 * (1.0 - np.cos(t)))) / (t * t)
    return np.where(small, 1.0 / 12.0 + t2 / 720.0 + t2 * t2 / 30240.0, val)


# ----------------------------------------------------------------------------------------------
# rotation-vector helpers
def rotvec_to_matrix(rotvec) -> np.ndarray:
    return so3_exp(rotvec)


def matrix_to_rotvec(R) -> np.ndarray:
    return so3_log(R)


def rotvec_relative(R_ref, R) -> np.ndarray:
    """log(R_ref^T R): R expressed as a rotation vector in the tangent space at R_ref (body side)."""
    return so3_log(np.swapaxes(_f64(R_ref), -1, -2) @ _f64(R))


def rotvec_apply(R_ref, rotvec) -> np.ndarray:
    """R_ref exp(rotvec): inverse of ``rotvec_relative``."""
    return _f64(R_ref) @ so3_exp(rotvec)


def so3_distance(R_a, R_b) -> np.ndarray:
    """Geodesic distance (rad, in [0, pi]) between rotations: angle of R_a^T R_b."""
    return so3_angle(np.swapaxes(_f64(R_a), -1, -2) @ _f64(R_b))


def axis_angle_to_matrix(axis, angle) -> np.ndarray:
    axis = _f64(axis)
    axis = axis / np.linalg.norm(axis, axis=-1, keepdims=True)
    return so3_exp(axis * _f64(angle)[..., None])


def rot_x(a) -> np.ndarray:
    return axis_angle_to_matrix(np.broadcast_to([1.0, 0, 0], np.shape(a) + (3,)), a)


def rot_y(a) -> np.ndarray:
    return axis_angle_to_matrix(np.broadcast_to([0, 1.0, 0], np.shape(a) + (3,)), a)


def rot_z(a) -> np.ndarray:
    return axis_angle_to_matrix(np.broadcast_to([0, 0, 1.0], np.shape(a) + (3,)), a)


# ----------------------------------------------------------------------------------------------
# quaternions (I/O only)
def _check_order(order: str) -> None:
    if order not in ("wxyz", "xyzw"):
        raise ValueError(f"quaternion order {order!r}; expected 'wxyz' (MuJoCo) or 'xyzw' (scipy)")


def quat_to_matrix(q, order: str = "wxyz") -> np.ndarray:
    """Unit quaternion (..., 4) in the named order -> (..., 3, 3). Input is normalised first."""
    _check_order(order)
    q = _f64(q)
    n = np.linalg.norm(q, axis=-1, keepdims=True)
    if np.any(n == 0):
        raise ValueError("quat_to_matrix: zero-norm quaternion")
    q = q / n
    if order == "wxyz":
        w, x, y, z = q[..., 0], q[..., 1], q[..., 2], q[..., 3]
    else:
        x, y, z, w = q[..., 0], q[..., 1], q[..., 2], q[..., 3]
    xx, yy, zz = x * x, y * y, z * z
    xy, xz, yz = x * y, x * z, y * z
    wx, wy, wz = w * x, w * y, w * z
    return np.stack(
        [
            np.stack([1 - 2 * (yy + zz), 2 * (xy - wz), 2 * (xz + wy)], -1),
            np.stack([2 * (xy + wz), 1 - 2 * (xx + zz), 2 * (yz - wx)], -1),
            np.stack([2 * (xz - wy), 2 * (yz + wx), 1 - 2 * (xx + yy)], -1),
        ],
        -2,
    )


def matrix_to_quat(R, order: str = "wxyz", canonical: bool = True) -> np.ndarray:
    """(..., 3, 3) -> unit quaternion (..., 4) in the named order (Shepperd's method, batched).

    ``canonical``: flip the sign so that w >= 0 (q and -q are the same rotation).
    """
    _check_order(order)
    R = _f64(R)
    m00, m11, m22 = R[..., 0, 0], R[..., 1, 1], R[..., 2, 2]
    tr = m00 + m11 + m22
    # four candidate (unnormalised) quaternions wxyz, each well conditioned for one case
    c0 = np.stack([1 + tr, R[..., 2, 1] - R[..., 1, 2], R[..., 0, 2] - R[..., 2, 0], R[..., 1, 0] - R[..., 0, 1]], -1)
    c1 = np.stack(
        [R[..., 2, 1] - R[..., 1, 2], 1 + m00 - m11 - m22, R[..., 0, 1] + R[..., 1, 0], R[..., 0, 2] + R[..., 2, 0]], -1
    )
    c2 = np.stack(
        [R[..., 0, 2] - R[..., 2, 0], R[..., 0, 1] + R[..., 1, 0], 1 - m00 + m11 - m22, R[..., 1, 2] + R[..., 2, 1]], -1
    )
    c3 = np.stack(
        [R[..., 1, 0] - R[..., 0, 1], R[..., 0, 2] + R[..., 2, 0], R[..., 1, 2] + R[..., 2, 1], 1 - m00 - m11 + m22], -1
    )
    cands = np.stack([c0, c1, c2, c3], -2)  # (..., 4, 4)
    k = np.argmax(np.stack([tr, m00, m11, m22], -1), axis=-1)
    q = np.take_along_axis(cands, k[..., None, None], axis=-2)[..., 0, :]
    q = q / np.linalg.norm(q, axis=-1, keepdims=True)
    if canonical:
        q = q * np.where(q[..., :1] < 0, -1.0, 1.0)
    if order == "xyzw":
        q = q[..., [1, 2, 3, 0]]
    return q


# ----------------------------------------------------------------------------------------------
def project_to_so3(M) -> np.ndarray:
    """Nearest rotation (Frobenius) to (..., 3, 3) via SVD, with the det = +1 correction."""
    M = _f64(M)
    U, _, Vt = np.linalg.svd(M)
    d = np.sign(np.linalg.det(U @ Vt))
    d = np.where(d == 0, 1.0, d)
    D = np.ones(M.shape[:-2] + (3,))
    D[..., 2] = d
    return (U * D[..., None, :]) @ Vt


def is_rotation(R, tol: float = 1e-6) -> np.ndarray:
    R = _f64(R)
    ortho = np.abs(np.swapaxes(R, -1, -2) @ R - np.eye(3)).max(axis=(-2, -1)) < tol
    return ortho & (np.abs(np.linalg.det(R) - 1.0) < tol)


def slerp_so3(R0, R1, s) -> np.ndarray:
    """Geodesic interpolation R0 exp(s log(R0^T R1)); s broadcast over leading dims (s in [0, 1])."""
    R0 = _f64(R0)
    w = rotvec_relative(R0, R1)
    return R0 @ so3_exp(w * _f64(s)[..., None])


def karcher_mean_so3(R, weights=None, iters: int = 50, tol: float = 1e-12) -> np.ndarray:
    """Weighted Karcher (Frechet, geodesic L2) mean of rotations along axis -3.

    R: (..., N, 3, 3); weights: (..., N) or None (uniform). Returns (..., 3, 3). Initialised with the
    chordal mean (SVD projection of the weighted sum), then Gauss-Newton steps on the tangent space,
    all batched over the leading dimensions.
    """
    R = _f64(R)
    N = R.shape[-3]
    if weights is None:
        w = np.full(R.shape[:-2], 1.0 / N)
    else:
        w = np.broadcast_to(_f64(weights), R.shape[:-2])
        w = w / np.sum(w, axis=-1, keepdims=True)
    M = project_to_so3(np.sum(w[..., None, None] * R, axis=-3))
    for _ in range(iters):
        r = rotvec_relative(M[..., None, :, :], R)  # (..., N, 3)
        delta = np.sum(w[..., None] * r, axis=-2)
        M = M @ so3_exp(delta)
        if np.max(np.linalg.norm(delta, axis=-1), initial=0.0) < tol:
            break
    return M


def random_rotation(rng: np.random.Generator, shape=()) -> np.ndarray:
    """Uniformly distributed rotations (Haar), ``shape + (3, 3)``."""
    shape = (shape,) if np.isscalar(shape) else tuple(int(n) for n in shape)
    q = rng.standard_normal(shape + (4,))
    return quat_to_matrix(q, "wxyz")
