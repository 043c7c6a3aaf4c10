"""Nominal joint impedance gains from the arm's own inertia: each joint a spring-damper of a chosen
bandwidth and damping ratio about the inertia it moves at the home posture.

    M_ii(q) = armature + sum over the links below joint i of m |z_i x (c - p_i)|^2 + z_i^T I_c z_i
    K_i = M_ii omega^2,   D_i = min(2 zeta omega M_ii, D_MAX)

(z_i, p_i the joint's axis and a point on it, c and I_c a link's centre of mass and inertia about it,
all in {S}: the diagonal of the joint-space mass matrix, as a rigid-body library's CRBA gives it; a test
compares it with Pinocchio's.) The task's gripper is not counted (its weight is small beside the links';
the bias term carries it). OMEGA is the bandwidth the Gen3's tuned gains give its joints at home
(docs/robots.md), the damping ratio lower than its (the law damps towards zero velocity, so D / K =
2 zeta / omega is a lag behind a moving target). D_MAX keeps the damping of the velocity estimate's
noise inside the torque filter's default rate limit (a heavier damping rate-limits most control steps
of a heavy joint: docs/robots.md).
"""

from __future__ import annotations

import numpy as np

from lfd.kinematics import urdf as U

OMEGA = 30.0  # rad/s: the Gen3's tuned gains put its joints at 23-38 rad/s (median 31) at home
ZETA = 0.4  # chosen on development draws (the Gen3's: 0.6-1.25; docs/robots.md)
D_MAX = 30.0  # N m s/rad (chosen on development draws: docs/robots.md)


def _rotation(axis: np.ndarray, angle: float) -> np.ndarray:
    a = axis / np.linalg.norm(axis)
    K = np.array([[0, -a[2], a[1]], [a[2], 0, -a[0]], [-a[1], a[0], 0]])
    T = np.eye(4)
    T[:3, :3] = np.eye(3) + np.sin(angle) * K + (1 - np.cos(angle)) * K @ K
    return T


def joint_inertia(chain, inertials: dict, q, armature: float = 0.0) -> np.ndarray:
    """(n,) the diagonal of the joint-space mass matrix at q, kg m^2: ``chain`` the joints from the base
    to the tool link (``urdf.parse_serial_chain``), ``inertials`` ``urdf.link_inertials``."""
    q = iter(np.asarray(q, float))
    T = np.eye(4)
    axes, points, bodies = [], [], []  # joint axes/points in {S}; per link (index of the last joint above, m, c, I)
    for j in chain:
        T = T @ U.origin_matrix(j.xyz, j.rpy)
        if j.type != "fixed":
            a = np.asarray(j.axis, float)
            axes.append(T[:3, :3] @ (a / np.linalg.norm(a)))
            points.append(T[:3, 3].copy())
            T = T @ _rotation(a, next(q))
        if j.child in inertials and axes:
            m, T_L_C, I_C = inertials[j.child]
            T_S_C = T @ T_L_C
            bodies.append((len(axes) - 1, m, T_S_C[:3, 3], T_S_C[:3, :3] @ I_C @ T_S_C[:3, :3].T))
    z, p = np.array(axes), np.array(points)
    M = np.full(len(z), float(armature))
    for last, m, c, I_S in bodies:
        zi, r = z[: last + 1], c[None] - p[: last + 1]
        M[: last + 1] += m * np.sum(np.cross(zi, r) ** 2, axis=1) + np.einsum("ij,jk,ik->i", zi, I_S, zi)
    return M


def nominal_gains(
    inertia: np.ndarray, omega: float = OMEGA, zeta: float = ZETA, d_max: float = D_MAX
) -> tuple[np.ndarray, np.ndarray]:
    """(K N m/rad, D N m s/rad) per joint for the joint inertias ``inertia`` (kg m^2)."""
    inertia = np.asarray(inertia, float)
    return inertia * omega**2, np.minimum(2.0 * zeta * omega * inertia, d_max)
