import numpy as np
from scipy.spatial.transform import Rotation

from lfd.geometry import random_rotation, se3_distance, se3_exp, se3_from_Rp, transform_points
from lfd.mocap.fit import gauss_newton, kabsch, solvable


def _data(markers, n=200, noise=0.0, seed=0):
    rng = np.random.default_rng(seed)
    X = markers.gripper_points()
    T = se3_from_Rp(random_rotation(rng, n), rng.uniform(-1, 1, (n, 3)))
    Y = transform_points(T[:, None], X[None]) + noise * rng.standard_normal((n, len(X), 3))
    return X, T, Y, rng


def test_kabsch_exact_and_subsets(markers):
    X, T, Y, rng = _data(markers)
    Y[::3, 1] = np.nan  # any subset of 3 markers
    f = kabsch(X, Y)
    assert f.ok.all()
    dp, dr = se3_distance(f.T, T)
    assert dp.max() < 1e-12 and dr.max() < 1e-7
    assert np.nanmax(f.residual) < 1e-12
    assert (f.n_used[::3] == 3).all() and (f.n_used[1::3] == 4).all()


def test_kabsch_matches_scipy_weighted(markers):
    X, T, Y, rng = _data(markers, n=20, noise=1e-3)
    w = np.array([1.0, 2.0, 0.5, 3.0])
    f = kabsch(X, Y, w)
    for i in range(20):
        cx, cy = w @ X / w.sum(), w @ Y[i] / w.sum()
        R_ref, _ = Rotation.align_vectors(Y[i] - cy, X - cx, weights=w)
        np.testing.assert_allclose(f.T[i, :3, :3], R_ref.as_matrix(), atol=1e-9)


def test_unsolvable_frames(markers):
    X, T, Y, rng = _data(markers, n=3)
    Y[0, :2] = np.nan  # two markers left
    f = kabsch(X, Y)
    assert list(f.ok) == [False, True, True] and np.isnan(f.residual_rms[0])
    Xc = np.array([[0, 0, 0], [0.1, 0, 0], [0.2, 0, 0.0], [0, 0.1, 0.1]])
    w = np.array([[1, 1, 1, 0], [1, 1, 1, 1]], float)
    assert list(solvable(Xc, w)) == [False, True]  # three collinear markers do not fix a rotation


def test_gauss_newton_converges_to_least_squares_from_warm_start(markers):
    X, T, Y, rng = _data(markers, noise=2e-4)
    ref = kabsch(X, Y)
    # the previous frame of a demonstration: a few mm and degrees away
    T0 = T @ se3_exp(
        np.concatenate([0.005 * rng.standard_normal((len(T), 3)), 0.05 * rng.standard_normal((len(T), 3))], 1)
    )
    g = gauss_newton(X, Y, T0, iterations=10)
    dp, dr = se3_distance(g.T, ref.T)
    assert dp.max() < 1e-10 and dr.max() < 1e-9
    assert g.iterations <= 6
    # damping slows it down but stays on the same optimum given enough steps
    g2 = gauss_newton(X, Y, T0, iterations=50, damping=0.1)
    assert se3_distance(g2.T, ref.T)[0].max() < 1e-7


def test_gauss_newton_huber_downweights_an_outlier(markers):
    X, T, Y, rng = _data(markers, n=50, noise=1e-4)
    Y[:, 2] += 0.004  # 4 mm off on one of four markers
    plain = kabsch(X, Y)
    hub = gauss_newton(X, Y, plain.T, iterations=30, huber=5e-4)
    assert se3_distance(hub.T, T)[0].mean() < 0.6 * se3_distance(plain.T, T)[0].mean()
