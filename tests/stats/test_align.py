"""DTW through dtaidistance: the optimal path of the textbook dynamic program, inside its band."""

import numpy as np

from lfd.stats.align import dtw_path, dtw_time_map


def _dp_cost(a, b, band):
    """The minimal accumulated Euclidean cost by the textbook O(n m) recursion (the reference)."""
    n, m = len(a), len(b)
    w = np.inf if band is None else np.floor(band * (max(n, m) - 1))
    D = np.full((n + 1, m + 1), np.inf)
    D[0, 0] = 0.0
    for i in range(1, n + 1):
        for j in range(1, m + 1):
            if abs(i - j) <= w:
                D[i, j] = np.linalg.norm(a[i - 1] - b[j - 1]) + min(D[i - 1, j - 1], D[i - 1, j], D[i, j - 1])
    return D[n, m]


def _path_cost(a, b, path):
    return float(np.linalg.norm(a[path[:, 0]] - b[path[:, 1]], axis=1).sum())


def test_dtw_path_is_the_optimal_monotone_path_within_the_band():
    rng = np.random.default_rng(3)
    t = np.linspace(0, 1, 60)
    a = np.stack([np.sin(6 * t + 0.4 * np.sin(3 * t)), np.cos(4 * t)], 1) + 0.05 * rng.standard_normal((60, 2))
    b = np.stack([np.sin(6 * t), np.cos(4 * t + 0.2)], 1) + 0.05 * rng.standard_normal((60, 2))
    for band in (None, 0.1, 0.3):
        path = dtw_path(a, b, band)
        assert (path[0] == 0).all() and (path[-1] == [59, 59]).all()
        steps = np.diff(path, axis=0)
        assert ((steps >= 0) & (steps <= 1)).all() and (steps.sum(1) >= 1).all()  # monotone, no jumps
        if band is not None:
            assert np.abs(path[:, 0] - path[:, 1]).max() <= np.floor(band * 59)
        np.testing.assert_allclose(_path_cost(a, b, path), _dp_cost(a, b, band), rtol=1e-12)


def test_dtw_time_map_recovers_a_known_time_warp():
    # b is a played faster in its middle: mapping a's clock onto b's must invert that warp
    t = np.linspace(0, 10, 1001)
    warp = t + 0.8 * np.sin(np.pi * t / 10)  # monotone, fixed ends
    f = lambda s: np.stack([np.sin(s), np.cos(0.7 * s)], 1)  # noqa: E731
    t_b = np.linspace(0, 10, 801)
    new_t = dtw_time_map(t, f(t), t_b, f(t_b + 0.8 * np.sin(np.pi * t_b / 10)), max_points=300, band=0.2)
    # sample t of a matches b's time s where s + 0.8 sin(pi s / 10) = t
    s = np.interp(t, warp, t)
    assert np.abs(new_t - s)[50:-50].max() < 0.1
    assert (np.diff(new_t) >= 0).all()
