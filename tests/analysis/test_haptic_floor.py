"""The demonstrations' own haptic spread: each one against the mean of the others, by the replay's metric."""

import numpy as np
import pytest

from lfd.studies.haptic_floor import leave_one_out_rmse

T = np.linspace(0.0, 10.0, 501)


def demos(n=4):
    base = np.zeros((len(T), 6))
    base[:, 2] = -3.0 * np.exp(-(((T - 6.0) / 0.8) ** 2))  # a press
    base[:, 5] = 0.6 * np.exp(-(((T - 7.5) / 0.6) ** 2))  # a twist
    return np.repeat(base[None], n, axis=0)


def test_identical_demonstrations_have_no_spread_and_an_offset_one_shows_its_offset():
    W = demos()
    np.testing.assert_allclose(leave_one_out_rmse(T, W), 0.0, atol=1e-9)
    W[3, :, 2] += 0.5  # one demonstration presses 0.5 N harder throughout
    R = leave_one_out_rmse(T, W)
    # against the three others' mean: the offset (DTW trims a little of it by sliding along the press)
    assert 0.8 * 0.5 < R[3, 2] <= 0.5 + 1e-9
    np.testing.assert_allclose(R[:3, 2], R[0, 2])  # the three others see a third of it in their mean
    assert 0.8 * 0.5 / 3 < R[0, 2] <= 0.5 / 3 + 1e-9
    np.testing.assert_allclose(R[:, [0, 1, 3, 4]], 0.0, atol=1e-9)
    assert np.all(R[:, 5] < 0.02 * 0.6)  # the twist, barely shifted by that warping


def test_a_demonstration_late_by_a_fraction_of_a_second_is_aligned_not_penalised():
    W = demos()
    late = demos(1)[0]
    late[:, 2] = np.interp(T - 0.3, T, W[0, :, 2])
    late[:, 5] = np.interp(T - 0.3, T, W[0, :, 5])
    W[1] = late
    R = leave_one_out_rmse(T, W)
    on_clock = np.sqrt(np.mean((late[:, 2] - W[0, :, 2]) ** 2))
    assert R[1, 2] < 0.3 * on_clock


def test_a_demonstration_without_wrench_is_skipped_and_one_alone_is_refused():
    W = demos(3)
    W[2] = np.nan
    R = leave_one_out_rmse(T, W)
    assert np.all(np.isnan(R[2])) and np.all(np.isfinite(R[:2]))
    with pytest.raises(ValueError, match="at least 2"):
        leave_one_out_rmse(T, demos(1))
