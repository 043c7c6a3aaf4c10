"""SO(3)/SE(3) round trips, edge cases near 0 and pi, and agreement with scipy.spatial.transform."""

import numpy as np
import pytest
from scipy.spatial.transform import Rotation, Slerp

import lfd.geometry as g


@pytest.fixture
def rng():
    return np.random.default_rng(0)


def _rotvecs_all_regimes(rng, n=200):
    """Random rotation vectors plus angles right at 0, tiny, pi/2, pi - tiny and pi."""
    axes = rng.standard_normal((n, 3))
    axes /= np.linalg.norm(axes, axis=1, keepdims=True)
    angles = np.concatenate(
        [
            rng.uniform(0, np.pi, n - 10),
            [0.0, 1e-12, 1e-7, 1e-4, np.pi / 2, np.pi - 1e-3, np.pi - 1e-6, np.pi - 1e-9, np.pi - 1e-12, np.pi],
        ]
    )
    return axes * angles[:, None]


def test_hat_vee(rng):
    w = rng.standard_normal((5, 7, 3))
    v = rng.standard_normal((5, 7, 3))
    K = g.hat(w)
    assert K.shape == (5, 7, 3, 3)
    np.testing.assert_allclose(np.einsum("...ij,...j->...i", K, v), np.cross(w, v), atol=1e-14)
    np.testing.assert_allclose(g.vee(K), w)
    np.testing.assert_allclose(K, -np.swapaxes(K, -1, -2))


def test_exp_matches_scipy(rng):
    rv = _rotvecs_all_regimes(rng)
    np.testing.assert_allclose(g.so3_exp(rv), Rotation.from_rotvec(rv).as_matrix(), atol=1e-14)


def test_log_round_trip_all_regimes(rng):
    rv = _rotvecs_all_regimes(rng)
    R = g.so3_exp(rv)
    back = g.so3_log(R)
    # same rotation, angle in [0, pi]
    np.testing.assert_allclose(g.so3_exp(back), R, atol=1e-12)
    ang = np.linalg.norm(back, axis=1)
    assert np.all(ang <= np.pi + 1e-12)
    # away from exactly pi the log is unique: it must equal the input
    ok = np.linalg.norm(rv, axis=1) < np.pi - 1e-10
    np.testing.assert_allclose(back[ok], rv[ok], atol=1e-9)
    # near pi: the axis is still accurate (not the sqrt(eps) loss of the naive formula)
    near = (np.linalg.norm(rv, axis=1) > np.pi - 1e-3) & ok
    np.testing.assert_allclose(back[near], rv[near], atol=1e-9)


def test_log_matches_scipy_and_tiny_angles(rng):
    R = Rotation.random(500, random_state=1)
    np.testing.assert_allclose(g.so3_log(R.as_matrix()), R.as_rotvec(), atol=1e-10)
    tiny = np.array([[1e-10, -2e-10, 3e-10]])
    np.testing.assert_allclose(g.so3_log(g.so3_exp(tiny)), tiny, rtol=1e-6, atol=1e-20)


def test_angle_and_distance(rng):
    rv = _rotvecs_all_regimes(rng)
    np.testing.assert_allclose(g.so3_angle(g.so3_exp(rv)), np.linalg.norm(rv, axis=1), atol=1e-12)
    Ra, Rb = g.random_rotation(rng, 50), g.random_rotation(rng, 50)
    ref = (Rotation.from_matrix(Ra).inv() * Rotation.from_matrix(Rb)).magnitude()
    np.testing.assert_allclose(g.so3_distance(Ra, Rb), ref, atol=1e-10)


def test_quaternion_orders_match_scipy(rng):
    R = Rotation.random(300, random_state=2)
    q_xyzw = R.as_quat()
    q_wxyz = q_xyzw[:, [3, 0, 1, 2]]
    np.testing.assert_allclose(g.quat_to_matrix(q_wxyz, "wxyz"), R.as_matrix(), atol=1e-14)
    np.testing.assert_allclose(g.quat_to_matrix(q_xyzw, "xyzw"), R.as_matrix(), atol=1e-14)
    q = g.matrix_to_quat(R.as_matrix(), "wxyz")
    assert np.all(q[:, 0] >= 0)
    sign = np.sign(q_wxyz[:, :1])
    np.testing.assert_allclose(q, q_wxyz * sign, atol=1e-12)
    np.testing.assert_allclose(g.matrix_to_quat(R.as_matrix(), "xyzw"), q_xyzw * sign, atol=1e-12)
    # 180 deg rotations (w = 0): every Shepperd branch
    for Rm in [np.diag([1.0, -1, -1]), np.diag([-1.0, 1, -1]), np.diag([-1.0, -1, 1])]:
        np.testing.assert_allclose(g.quat_to_matrix(g.matrix_to_quat(Rm)), Rm, atol=1e-14)
    with pytest.raises(ValueError, match="order"):
        g.quat_to_matrix(q_wxyz, "wxzy")


def test_project_to_so3(rng):
    R = g.random_rotation(rng, (4, 6))
    noisy = R + 1e-3 * rng.standard_normal(R.shape)
    P = g.project_to_so3(noisy)
    assert np.all(g.is_rotation(P))
    assert g.so3_distance(P, R).max() < 5e-3
    # a reflection is mapped to a proper rotation
    P2 = g.project_to_so3(np.diag([1.0, 1.0, -1.0]))
    assert np.isclose(np.linalg.det(P2), 1.0)


def test_jacobians(rng):
    phi = rng.standard_normal((20, 3))
    d = 1e-7 * rng.standard_normal((20, 3))
    Jl = g.so3_left_jacobian(phi)
    lhs = g.so3_exp(phi + d)
    rhs = g.so3_exp(np.einsum("nij,nj->ni", Jl, d)) @ g.so3_exp(phi)
    np.testing.assert_allclose(lhs, rhs, atol=1e-12)
    Jr = g.so3_right_jacobian(phi)
    rhs = g.so3_exp(phi) @ g.so3_exp(np.einsum("nij,nj->ni", Jr, d))
    np.testing.assert_allclose(lhs, rhs, atol=1e-12)
    np.testing.assert_allclose(g.so3_left_jacobian_inv(phi) @ Jl, np.broadcast_to(np.eye(3), Jl.shape), atol=1e-12)
    small = np.array([[1e-6, 0, 0], [0, 0, 0.0]])
    np.testing.assert_allclose(g.so3_left_jacobian(small), np.broadcast_to(np.eye(3), (2, 3, 3)), atol=1e-6)


def test_se3_exp_log_inverse(rng):
    rho = rng.standard_normal((100, 3))
    phi = _rotvecs_all_regimes(rng, 100)
    phi = phi[np.linalg.norm(phi, axis=1) < np.pi - 1e-9]
    xi = np.concatenate([rho[: len(phi)], phi], -1)
    T = g.se3_exp(xi)
    np.testing.assert_allclose(g.se3_log(T), xi, atol=1e-8)
    Ti = g.se3_inv(T)
    np.testing.assert_allclose(T @ Ti, np.broadcast_to(np.eye(4), T.shape), atol=1e-12)
    np.testing.assert_allclose(Ti, np.linalg.inv(T), atol=1e-10)
    # exp of a pure translation is that translation
    np.testing.assert_allclose(g.se3_exp([1.0, 2, 3, 0, 0, 0])[:3, 3], [1, 2, 3])
    # log near pi still round-trips the pose
    Tpi = g.se3_from_Rp(np.diag([1.0, -1, -1]), [0.1, 0.2, 0.3])
    np.testing.assert_allclose(g.se3_exp(g.se3_log(Tpi)), Tpi, atol=1e-12)


def test_se3_compose_transform_adjoint(rng):
    T1 = g.se3_from_Rp(g.random_rotation(rng, 10), rng.standard_normal((10, 3)))
    T2 = g.se3_from_Rp(g.random_rotation(rng, 10), rng.standard_normal((10, 3)))
    p = rng.standard_normal((10, 5, 3))
    a = g.transform_points(g.se3_compose(T1, T2)[:, None], p)
    b = g.transform_points(T1[:, None], g.transform_points(T2[:, None], p))
    np.testing.assert_allclose(a, b, atol=1e-12)
    xi = rng.standard_normal((10, 6)) * 0.3
    lhs = T1 @ g.se3_exp(xi) @ g.se3_inv(T1)
    rhs = g.se3_exp(np.einsum("nij,nj->ni", g.se3_adjoint(T1), xi))
    np.testing.assert_allclose(lhs, rhs, atol=1e-10)


def test_slerp_matches_scipy(rng):
    R0, R1 = g.random_rotation(rng, 2)
    s = np.linspace(0, 1, 11)
    ours = g.slerp_so3(R0[None], R1[None], s)
    ref = Slerp([0, 1], Rotation.from_matrix(np.stack([R0, R1])))(s).as_matrix()
    np.testing.assert_allclose(ours, ref, atol=1e-12)


def test_interp_time_series(rng):
    t = np.array([0.0, 1.0, 3.0])
    R = g.random_rotation(rng, 3)
    T = g.se3_from_Rp(R, rng.standard_normal((3, 3)))
    tq = np.array([-1.0, 0.0, 0.5, 2.0, 3.0, 4.0])
    ref = Slerp(t, Rotation.from_matrix(R))(np.clip(tq, 0, 3)).as_matrix()
    np.testing.assert_allclose(g.interp_so3(tq, t, R), ref, atol=1e-12)
    Tq = g.interp_se3(tq, t, T, interp="decoupled")
    np.testing.assert_allclose(Tq[:, :3, :3], ref, atol=1e-12)
    np.testing.assert_allclose(Tq[2, :3, 3], 0.5 * (T[0, :3, 3] + T[1, :3, 3]))
    Tg = g.interp_se3(tq, t, T, interp="geodesic")
    np.testing.assert_allclose(Tg[:, :3, :3], ref, atol=1e-12)  # same rotation path
    np.testing.assert_allclose(Tg[[1, 4]], T[[0, 2]], atol=1e-12)  # hits the samples
    with pytest.raises(ValueError, match="increasing"):
        g.interp_so3(tq, np.array([0.0, 0.0, 1.0]), R)


def test_karcher_mean(rng):
    # known mean: perturb a centre symmetrically (+d, -d) -> mean is exactly the centre
    C = g.random_rotation(rng, 7)
    d = 0.4 * rng.standard_normal((7, 5, 3))
    Rs = np.concatenate([C[:, None] @ g.so3_exp(d), C[:, None] @ g.so3_exp(-d)], axis=1)
    M = g.karcher_mean_so3(Rs)
    assert g.so3_distance(M, C).max() < 1e-10
    # first-order optimality: weighted tangent mean vanishes; matches scipy's chordal mean closely
    w = rng.uniform(0.1, 1, (7, 10))
    Mw = g.karcher_mean_so3(Rs, w)
    r = g.rotvec_relative(Mw[:, None], Rs)
    np.testing.assert_allclose(np.sum(w[..., None] * r, 1), 0, atol=1e-10)
    chordal = Rotation.from_matrix(Rs[0]).mean().as_matrix()
    assert g.so3_distance(M[0], chordal) < 0.05
    # works for rotations clustered around 180 deg (the gripper pointing down)
    Cpi = np.diag([1.0, -1, -1])
    Rpi = Cpi @ g.so3_exp(0.05 * rng.standard_normal((200, 3)))
    assert g.so3_distance(g.karcher_mean_so3(Rpi), Cpi) < 0.01


def test_se3_interp_bad_mode():
    with pytest.raises(ValueError, match="geodesic"):
        g.se3_interp(np.eye(4), np.eye(4), 0.5, interp="linear")


def test_rotvec_helpers(rng):
    Rref = g.random_rotation(rng, 8)
    R = g.random_rotation(rng, 8)
    r = g.rotvec_relative(Rref, R)
    np.testing.assert_allclose(g.rotvec_apply(Rref, r), R, atol=1e-12)
    np.testing.assert_allclose(g.rot_z(np.pi / 2) @ [1.0, 0, 0], [0, 1, 0], atol=1e-15)
    np.testing.assert_allclose(
        g.rot_x(np.array([0.3, 0.4])), Rotation.from_euler("x", [[0.3], [0.4]]).as_matrix(), atol=1e-14
    )
