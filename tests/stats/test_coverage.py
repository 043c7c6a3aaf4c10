"""Coverage of the reference times by the trials: exclusion at the end, refusal at the start or
inside, short stretches bridged, and the summary's numbers (on hand-made Demos)."""

from __future__ import annotations

import numpy as np
import pytest

from lfd.errors import InputError
from lfd.stats.coverage import observed_times
from lfd.stats.dataset import Demos


def _demos(gaps: list[list[tuple[float, float]]], n: int = 1001, T: float = 10.0) -> Demos:
    t = np.linspace(0, T, n)
    ts, ys, tg = [], [], []
    for g in gaps:
        keep = np.ones(n, bool)
        for a, b in g:
            keep &= ~((t >= a) & (t <= b))
        idx = np.flatnonzero(keep)
        ts.append(t[idx])
        ys.append(np.zeros((idx.size, 7)))
        inner = [(a, b) for a, b in g if 0 < a and b < T]  # leading/trailing stretches are outside the span
        tg.append(np.array(inner).reshape(-1, 2))
    return Demos(
        [f"trial_{i}" for i in range(len(gaps))],
        ts,
        ys,
        np.eye(3),
        [None] * len(gaps),
        [None] * len(gaps),
        tg,
        [T] * len(gaps),
    )


def test_all_observed_keeps_every_time_and_says_so():
    d = _demos([[], []])
    t = d.query_times(100.0)
    kept, cov = observed_times(d, t, 2, 0.5)
    assert np.array_equal(kept, t)
    assert cov["min_count"] == 2 and cov["observed_fraction"] == 1.0 and cov["below"] == [] and cov["excluded_s"] == 0


def test_a_thin_end_is_excluded():
    d = _demos([[(7.0, 10.0)], []])
    kept, cov = observed_times(d, d.query_times(100.0), 2, 0.5)
    assert kept[-1] == pytest.approx(6.99) and cov["excluded_s"] == pytest.approx(3.01, abs=0.02)
    assert cov["below"][0][0] == pytest.approx(7.0, abs=0.02)


def test_a_thin_start_or_middle_is_refused_a_short_one_bridged():
    with pytest.raises(
        InputError, match=r"from 0.00 s to (2.9|3.0)\d s only 1 of 2 trials observe the gripper \(unseen: trial_0\)"
    ):
        observed_times(d := _demos([[(0.0, 3.0)], []]), d.query_times(100.0), 2, 0.5)
    with pytest.raises(InputError, match=r"from 4.0\d s to (5.9|6.0)\d s only 1 of 2"):
        observed_times(d := _demos([[(4.0, 6.0)], []]), d.query_times(100.0), 2, 0.5)
    d = _demos([[(4.0, 4.3)], []])
    kept, cov = observed_times(d, d.query_times(100.0), 2, 0.5)
    assert len(kept) == 1001 and cov["min_count"] == 1 and len(cov["below"]) == 1
    kept, cov = observed_times(d, d.query_times(100.0), 1, 0.5)  # one trial enough: nothing below
    assert cov["below"] == [] and len(cov["spans_not_all_observed"]) == 1


def test_no_time_with_enough_trials_is_refused():
    d = _demos([[(0.0, 5.5)], [(4.5, 10.0)]])  # never two trials at once
    with pytest.raises(InputError, match="observe the gripper"):
        observed_times(d, np.linspace(0, 10, 1001), 2, 0.5)
