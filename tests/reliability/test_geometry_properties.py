"""Property tests (hypothesis) of lfd.geometry: SO(3)/SE(3) exp/log, quaternions, interpolation,
Karcher mean and batched shapes, including the angles near 0 and near pi where formulas break."""

from __future__ import annotations

import numpy as np
from hypothesis import assume, example, given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import array_shapes

from lfd import geometry as G

SETTINGS = settings(max_examples=150, deadline=None)
unit = st.floats(-1.0, 1.0, allow_nan=False)


@st.composite
def axes(draw):
    v = np.array([draw(unit), draw(unit), draw(unit)])
    assume(np.linalg.norm(v) > 0.1)
    return v / np.linalg.norm(v)


@st.composite
def rotations(draw):
    q = np.array([draw(unit) for _ in range(4)])
    assume(np.linalg.norm(q) > 0.1)
    return G.quat_to_matrix(q, "wxyz")


# angles: anywhere, very small, and within [1e-12, 1e-2] of pi
angles_any = st.floats(0.0, np.pi - 1e-6)
angles_small = st.one_of(st.just(0.0), st.floats(1e-150, 1e-100), st.floats(1e-12, 1e-4))
pi_gap = st.floats(1e-12, 1e-2)


def _close_rot(A, B, atol):
    np.testing.assert_allclose(A, B, atol=atol, rtol=0)


# ------------------------------------------------------------------------------------ exp / log
@SETTINGS
@given(a=axes(), th=angles_any)
def test_so3_log_inverts_exp_below_pi(a, th):
    w = a * th
    R = G.so3_exp(w)
    assert G.is_rotation(R, 1e-12)
    np.testing.assert_allclose(G.so3_log(R), w, atol=1e-9 if th < np.pi - 1e-3 else 2e-6)


@SETTINGS
@given(a=axes(), th=angles_small)
def test_so3_exp_log_near_zero_relative_accuracy(a, th):
    w = a * th
    r = G.so3_log(G.so3_exp(w))
    # relative error, not just absolute: the Taylor branch must keep the tiny angle itself
    assert np.linalg.norm(r - w) <= 1e-8 * th + 1e-15
    np.testing.assert_allclose(G.so3_angle(G.so3_exp(w)), th, rtol=1e-8, atol=0)
    assert np.isfinite(G.so3_left_jacobian_inv(w)).all() and np.isfinite(G.se3_log(G.se3_exp(np.r_[w, w]))).all()


@SETTINGS
@given(a=axes(), gap=pi_gap)
def test_so3_log_near_pi(a, gap):
    th = np.pi - gap
    R = G.so3_exp(a * th)
    r = G.so3_log(R)
    assert abs(np.linalg.norm(r) - th) < 1e-7
    _close_rot(G.so3_exp(r), R, 1e-9)
    # the axis is recovered with its sign while the angle is below pi by more than round-off
    if gap > 1e-6:
        np.testing.assert_allclose(r / np.linalg.norm(r), a, atol=1e-6)


@SETTINGS
@given(a=axes(), exact=st.booleans())
@example(a=np.array([1.0, 0, 0]), exact=True)
@example(a=np.array([0, 1.0, 0]), exact=True)
@example(a=np.array([0, 0, 1.0]), exact=True)
def test_so3_log_at_exactly_pi_is_a_valid_log(a, exact):
    # exact: the half-turn 2 a a^T - I, symmetric to the last bit (no sign in the antisymmetric part)
    R = 2.0 * np.outer(a, a) - np.eye(3) if exact else G.so3_exp(a * np.pi)
    r = G.so3_log(R)
    assert abs(np.linalg.norm(r) - np.pi) < 1e-7
    _close_rot(G.so3_exp(r), R, 1e-14)
    assert min(np.linalg.norm(r - a * np.pi), np.linalg.norm(r + a * np.pi)) < 1e-6


@SETTINGS
@given(R=rotations())
def test_so3_exp_inverts_log_everywhere(R):
    r = G.so3_log(R)
    assert np.linalg.norm(r) <= np.pi + 1e-12
    _close_rot(G.so3_exp(r), R, 1e-9)


@SETTINGS
@given(R=rotations(), p=st.lists(st.floats(-10, 10), min_size=3, max_size=3))
def test_se3_exp_log_round_trip(R, p):
    assume(G.so3_angle(R) < np.pi - 1e-4)  # at pi the twist's rotation part has two valid signs
    T = G.se3_from_Rp(R, np.array(p))
    xi = G.se3_log(T)
    np.testing.assert_allclose(G.se3_exp(xi), T, atol=1e-8)
    np.testing.assert_allclose(G.se3_log(G.se3_exp(xi)), xi, atol=1e-7)
    np.testing.assert_allclose(G.se3_compose(T, G.se3_inv(T)), np.eye(4), atol=1e-12)


# ------------------------------------------------------------------------------------ quaternions
@SETTINGS
@given(q=st.lists(unit, min_size=4, max_size=4))
def test_quaternion_round_trip_up_to_sign(q):
    q = np.array(q)
    assume(np.linalg.norm(q) > 0.1)
    q = q / np.linalg.norm(q)
    R = G.quat_to_matrix(q, "wxyz")
    assert G.is_rotation(R, 1e-12)
    _close_rot(G.quat_to_matrix(-q, "wxyz"), R, 1e-15)  # q and -q: the same rotation
    back = G.matrix_to_quat(R, "wxyz")
    assert back[0] >= 0  # canonical sign
    assert min(np.abs(back - q).max(), np.abs(back + q).max()) < 1e-9
    raw = G.matrix_to_quat(R, "wxyz", canonical=False)
    assert min(np.abs(raw - q).max(), np.abs(raw + q).max()) < 1e-9
    # order naming: xyzw is the same numbers moved, and agrees with scipy (scalar last)
    from scipy.spatial.transform import Rotation

    xyzw = G.matrix_to_quat(R, "xyzw")
    np.testing.assert_allclose(xyzw, back[[1, 2, 3, 0]], atol=1e-15)
    _close_rot(Rotation.from_quat(xyzw).as_matrix(), R, 1e-12)
    _close_rot(G.quat_to_matrix(xyzw, "xyzw"), R, 1e-12)


@SETTINGS
@given(a=axes(), gap=pi_gap)
def test_quaternion_round_trip_near_pi(a, gap):
    """w ~ 0 near pi: the largest-component branch must keep the rotation exact."""
    R = G.so3_exp(a * (np.pi - gap))
    q = G.matrix_to_quat(R)
    _close_rot(G.quat_to_matrix(q), R, 1e-12)


# ------------------------------------------------------------------------------------ interpolation
@SETTINGS
@given(R0=rotations(), R1=rotations(), s=st.floats(0.0, 1.0))
def test_slerp_endpoints_and_geodesic(R0, R1, s):
    d = float(G.so3_distance(R0, R1))
    assume(d < np.pi - 1e-3)  # the geodesic is unique
    _close_rot(G.slerp_so3(R0, R1, 0.0), R0, 1e-12)
    _close_rot(G.slerp_so3(R0, R1, 1.0), R1, 1e-9)
    Rs = G.slerp_so3(R0, R1, s)
    assert G.is_rotation(Rs, 1e-10)
    # on the geodesic: distances add up and are proportional to s
    np.testing.assert_allclose(G.so3_distance(R0, Rs), s * d, atol=1e-8)
    np.testing.assert_allclose(G.so3_distance(Rs, R1), (1 - s) * d, atol=1e-8)


@SETTINGS
@given(
    R0=rotations(),
    R1=rotations(),
    p0=st.lists(st.floats(-5, 5), min_size=3, max_size=3),
    p1=st.lists(st.floats(-5, 5), min_size=3, max_size=3),
    s=st.floats(0.0, 1.0),
    how=st.sampled_from(["geodesic", "decoupled"]),
)
def test_se3_interp_endpoints_and_rotation_geodesic(R0, R1, p0, p1, s, how):
    assume(G.so3_distance(R0, R1) < np.pi - 1e-3)
    T0, T1 = G.se3_from_Rp(R0, np.array(p0)), G.se3_from_Rp(R1, np.array(p1))
    np.testing.assert_allclose(G.se3_interp(T0, T1, 0.0, interp=how), T0, atol=1e-12)
    np.testing.assert_allclose(G.se3_interp(T0, T1, 1.0, interp=how), T1, atol=1e-8)
    Ts = G.se3_interp(T0, T1, s, interp=how)
    R, p = G.se3_to_Rp(Ts)
    _close_rot(R, G.slerp_so3(R0, R1, s), 1e-8)  # both modes share the rotation path
    if how == "decoupled":
        np.testing.assert_allclose(p, (1 - s) * np.array(p0) + s * np.array(p1), atol=1e-10)
    else:  # the screw motion: a constant body twist
        xi = G.se3_log(G.se3_inv(T0) @ T1)
        np.testing.assert_allclose(Ts, T0 @ G.se3_exp(s * xi), atol=1e-8)


@SETTINGS
@given(R=st.lists(rotations(), min_size=2, max_size=6), q=st.floats(0.0, 1.0))
def test_interp_so3_hits_samples_and_holds_outside(R, q):
    R = np.stack(R)
    t = np.arange(len(R), dtype=float) * 0.5
    np.testing.assert_allclose(G.interp_so3(t, t, R), R, atol=1e-9)
    out = G.interp_so3(np.array([-1.0, t[-1] + 1.0]), t, R)
    _close_rot(out[0], R[0], 1e-12)
    _close_rot(out[1], R[-1], 1e-9)
    mid = G.interp_so3(np.array([t[0] + q * 0.5]), t, R)[0]
    _close_rot(mid, G.slerp_so3(R[0], R[1], q), 1e-9)


# ------------------------------------------------------------------------------------ Karcher mean
@SETTINGS
@given(
    C=rotations(),
    vs=st.lists(st.tuples(axes(), st.floats(0.0, 1.2)), min_size=1, max_size=5),
    w=st.lists(st.floats(0.1, 5.0), min_size=5, max_size=5),
)
def test_karcher_mean_of_symmetric_set_is_its_centre(C, vs, w):
    """{C exp(v_i), C exp(-v_i)} with equal weights per pair: the mean is C (angles < pi/2)."""
    V = np.stack([a * th for a, th in vs])
    R = np.concatenate([C @ G.so3_exp(V), C @ G.so3_exp(-V)])
    weights = np.concatenate([w[: len(V)], w[: len(V)]])
    _close_rot(G.karcher_mean_so3(R), C, 1e-9)
    _close_rot(G.karcher_mean_so3(R, weights), C, 1e-9)
    # first-order optimality: the weighted mean tangent vector at the mean vanishes
    M = G.karcher_mean_so3(R, weights)
    r = G.rotvec_relative(M[None], R)
    assert np.abs((weights[:, None] * r).sum(0)).max() < 1e-9
    # SE(3) mean: same rotation, weighted mean position
    p = np.arange(3 * len(R), dtype=float).reshape(-1, 3)
    Tm = G.se3_mean(G.se3_from_Rp(R, p), weights)
    _close_rot(Tm[:3, :3], C, 1e-9)
    np.testing.assert_allclose(Tm[:3, 3], (weights[:, None] * p).sum(0) / weights.sum(), atol=1e-9)


@SETTINGS
@given(C=rotations(), n=st.integers(1, 6))
def test_karcher_mean_of_identical_rotations(C, n):
    _close_rot(G.karcher_mean_so3(np.broadcast_to(C, (n, 3, 3))), C, 1e-12)


# ------------------------------------------------------------------------------------ batched shapes
@settings(max_examples=40, deadline=None)
@given(shape=array_shapes(min_dims=0, max_dims=3, min_side=1, max_side=4), seed=st.integers(0, 2**32 - 1))
def test_batched_shapes_match_elementwise(shape, seed):
    rng = np.random.default_rng(seed)
    w = rng.normal(size=shape + (3,)) * rng.uniform(0, 3.1, size=shape + (1,)) / np.sqrt(3)
    R = G.so3_exp(w)
    assert R.shape == shape + (3, 3)
    r = G.so3_log(R)
    assert r.shape == shape + (3,)
    q = G.matrix_to_quat(R)
    assert q.shape == shape + (4,) and G.quat_to_matrix(q).shape == shape + (3, 3)
    T = G.se3_from_Rp(R, rng.normal(size=shape + (3,)))
    assert T.shape == shape + (4, 4) and G.se3_log(T).shape == shape + (6,) and G.se3_inv(T).shape == T.shape
    assert G.so3_distance(R, R).shape == shape
    # each element of the batch equals the unbatched call
    flatR, flatw = R.reshape(-1, 3, 3), w.reshape(-1, 3)
    for i in range(flatR.shape[0]):
        np.testing.assert_array_equal(G.so3_exp(flatw[i]), flatR[i])
        np.testing.assert_allclose(G.so3_log(flatR[i]), r.reshape(-1, 3)[i], atol=1e-15)
    # Karcher mean over axis -3 keeps the leading dims
    if len(shape) >= 1:
        M = G.karcher_mean_so3(R)
        assert M.shape == shape[:-1] + (3, 3)
        if len(shape) >= 2:
            np.testing.assert_allclose(
                M[(0,) * (len(shape) - 1)], G.karcher_mean_so3(R[(0,) * (len(shape) - 1)]), atol=1e-12
            )
