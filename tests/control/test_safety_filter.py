"""The torque-limit safety filter: nothing past the limits, rate limited, every intervention counted."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from lfd.control.safety import TorqueLimitFilter
from lfd.kinematics.robot import load_robot

DT = 0.001

EFFORT = load_robot().tau_max  # the default robot's limits (39 / 9 N*m)


def test_within_limits_passes_unchanged():
    f = TorqueLimitFilter(EFFORT, rate=1000.0, dt=DT)
    tau = np.array([1.0, -2.0, 3.0, 0.5, 0.1, -0.2, 0.05])
    f.reset(tau)
    for _ in range(50):
        out = f(tau)
        assert np.array_equal(out, tau)
    assert f.interventions == 0 and f.events == []


@settings(max_examples=60, deadline=None)
@given(
    st.lists(
        st.lists(st.one_of(st.floats(allow_nan=True, allow_infinity=True, width=64)), min_size=7, max_size=7),
        min_size=1,
        max_size=40,
    )
)
def test_never_past_the_limits_or_the_rate(commands):
    f = TorqueLimitFilter(EFFORT, rate=500.0, dt=DT)
    prev = f.prev.copy()
    for c in commands:
        out = f(np.array(c))
        assert np.all(np.isfinite(out))
        assert np.all(np.abs(out) <= EFFORT)
        assert np.all(np.abs(out - prev) <= 500.0 * DT + 1e-12)
        prev = out


def test_drives_it_to_the_limit_and_counts():
    f = TorqueLimitFilter(EFFORT, rate=2000.0, dt=DT)
    huge = np.array([1e4, -1e4, 500.0, -80.0, 50.0, -20.0, 1e9])
    outs = np.array([f(huge) for _ in range(200)])
    assert np.all(np.abs(outs) <= EFFORT)
    np.testing.assert_array_equal(outs[-1], np.sign(huge) * EFFORT)  # saturated at the limits
    assert f.interventions == 200  # every step changed the request
    assert np.all(f.counts["clip"][[0, 1, 2, 3, 4, 5, 6]] > 0)
    assert f.counts["rate"].sum() > 0  # the first steps ramp at 2 N m per ms
    np.testing.assert_allclose(outs[0], np.sign(huge) * 2.0)
    assert len(f.events) == f.log_max
    step, joint, reason, req, applied = f.events[0]
    assert step == 0 and reason == "rate" and req == huge[joint]


def test_nonfinite_holds_the_previous_output():
    f = TorqueLimitFilter(EFFORT, rate=None, dt=DT)
    f.reset(np.full(7, 1.0))
    out = f(np.array([np.nan, 2, 2, 2, 2, 2, np.inf]))
    assert out[0] == 1.0 and out[6] == 1.0 and out[1] == 2.0
    assert f.counts["nonfinite"].tolist() == [1, 0, 0, 0, 0, 0, 1]


def test_bad_limits_rejected():
    with pytest.raises(ValueError):
        TorqueLimitFilter([39, 0, 1], rate=1.0, dt=DT)
    with pytest.raises(ValueError):
        TorqueLimitFilter(EFFORT, rate=-1.0, dt=DT)
