"""Batched SE(3) as 4x4 homogeneous matrices ``(..., 4, 4)``, float64.

Twist convention: ``xi = [rho, phi]`` (..., 6), translation part first (as pytorch-kinematics'
Jacobian rows: linear first), ``exp(xi) = [[exp(phi), J_l(phi) rho], [0, 1]]``.

Two interpolations are offered: ``interp="geodesic"`` (screw motion, T0 exp(s log(T0^-1 T1))) and
``interp="decoupled"`` (slerp on rotation, straight line on position; the usual choice for filling
capture gaps because the position path does not depend on where the origin of {G} is).
"""

from __future__ import annotations

import numpy as np

from lfd.geometry.so3 import (
    _f64,
    hat,
    karcher_mean_so3,
    rotvec_relative,
    slerp_so3,
    so3_distance,
    so3_exp,
    so3_left_jacobian,
    so3_left_jacobian_inv,
    so3_log,
)


def se3_from_Rp(R, p) -> np.ndarray:
    """(..., 3, 3), (..., 3) -> (..., 4, 4); broadcasts R against p."""
    R = _f64(R)
    p = _f64(p)
    shape = np.broadcast_shapes(R.shape[:-2], p.shape[:-1])
    T = np.zeros(shape + (4, 4))
    T[..., :3, :3] = R
    T[..., :3, 3] = p
    T[..., 3, 3] = 1.0
    return T


def se3_to_Rp(T) -> tuple[np.ndarray, np.ndarray]:
    T = _f64(T)
    return T[..., :3, :3], T[..., :3, 3]


def se3_inv(T) -> np.ndarray:
    """Inverse of a rigid transform: [[R^T, -R^T p], [0, 1]]."""
    R, p = se3_to_Rp(T)
    Rt = np.swapaxes(R, -1, -2)
    return se3_from_Rp(Rt, -np.einsum("...ij,...j->...i", Rt, p))


def se3_compose(*Ts) -> np.ndarray:
    """T_1 @ T_2 @ ... (broadcast over leading dims)."""
    out = _f64(Ts[0])
    for T in Ts[1:]:
        out = out @ _f64(T)
    return out


def transform_points(T, pts) -> np.ndarray:
    """Apply (..., 4, 4) to points (..., 3) (leading dims broadcast, e.g. T (N,1,4,4) and pts (N,M,3))."""
    R, p = se3_to_Rp(T)
    return np.einsum("...ij,...j->...i", R, _f64(pts)) + p


def se3_exp(xi) -> np.ndarray:
    """Twist (..., 6) = [rho, phi] -> (..., 4, 4)."""
    xi = _f64(xi)
    rho, phi = xi[..., :3], xi[..., 3:]
    V = so3_left_jacobian(phi)
    return se3_from_Rp(so3_exp(phi), np.einsum("...ij,...j->...i", V, rho))


def se3_log(T) -> np.ndarray:
    """(..., 4, 4) -> twist (..., 6) = [rho, phi]; rotation angle in [0, pi]."""
    R, p = se3_to_Rp(T)
    phi = so3_log(R)
    rho = np.einsum("...ij,...j->...i", so3_left_jacobian_inv(phi), p)
    return np.concatenate([rho, phi], -1)


def se3_adjoint(T) -> np.ndarray:
    """6x6 adjoint for twists [rho, phi]: Ad = [[R, hat(p) R], [0, R]]."""
    R, p = se3_to_Rp(T)
    A = np.zeros(R.shape[:-2] + (6, 6))
    A[..., :3, :3] = R
    A[..., 3:, 3:] = R
    A[..., :3, 3:] = hat(p) @ R
    return A


def se3_interp(T0, T1, s, interp: str = "geodesic") -> np.ndarray:
    """Interpolate between poses at fraction s (broadcast over leading dims)."""
    T0 = _f64(T0)
    T1 = _f64(T1)
    s = _f64(s)
    if interp == "geodesic":
        xi = se3_log(se3_inv(T0) @ T1)
        return T0 @ se3_exp(xi * s[..., None])
    if interp == "decoupled":
        R = slerp_so3(T0[..., :3, :3], T1[..., :3, :3], s)
        p = T0[..., :3, 3] + s[..., None] * (T1[..., :3, 3] - T0[..., :3, 3])
        return se3_from_Rp(R, p)
    raise ValueError(f"se3_interp: interp={interp!r}; expected 'geodesic' or 'decoupled'")


def se3_distance(T_a, T_b) -> tuple[np.ndarray, np.ndarray]:
    """(position distance m, rotation angle rad) between poses."""
    T_a = _f64(T_a)
    T_b = _f64(T_b)
    dp = np.linalg.norm(T_a[..., :3, 3] - T_b[..., :3, 3], axis=-1)
    return dp, so3_distance(T_a[..., :3, :3], T_b[..., :3, :3])


def se3_mean(T, weights=None) -> np.ndarray:
    """Mean pose along axis -3: Karcher mean rotation and weighted mean position."""
    T = _f64(T)
    N = T.shape[-3]
    w = np.full(T.shape[:-2], 1.0 / N) if weights is None else np.broadcast_to(_f64(weights), T.shape[:-2])
    w = w / w.sum(-1, keepdims=True)
    R = karcher_mean_so3(T[..., :3, :3], w)
    p = np.sum(w[..., None] * T[..., :3, 3], -2)
    return se3_from_Rp(R, p)


__all__ = [
    "se3_from_Rp",
    "se3_to_Rp",
    "se3_inv",
    "se3_compose",
    "transform_points",
    "se3_exp",
    "se3_log",
    "se3_adjoint",
    "se3_interp",
    "se3_distance",
    "se3_mean",
    "rotvec_relative",
]
