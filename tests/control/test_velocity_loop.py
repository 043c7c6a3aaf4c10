"""The loop a damping closes through the elastic joints' encoders and the velocity estimate
(lfd.control.velocity_loop): its bound, the composition's refusal above it, and the replay's chatter."""

import math

import numpy as np
import pytest

import lfd
from lfd.control import velocity_loop as vl
from lfd.errors import ConfigError


def _diverges(lam: float, dt=1e-3, fc=25.0, delay=1, fb=500.0, n=20000) -> bool:
    """The loop of the module docstring stepped in time (not through its transfer function): the torque
    -lam k v, applied after the period and the delay through the lag, read back by the encoder as tau / k."""
    a = 1 - math.exp(-2 * math.pi * fc * dt)
    b = 1 - math.exp(-2 * math.pi * fb * dt)
    cmd = [0.0] * delay  # the commands not yet applied
    u = v = q_prev = 0.0
    q = 1e-6  # a kick
    for _ in range(n):
        v += a * ((q - q_prev) / dt - v)
        q_prev = q
        cmd.append(-lam * v)  # tau / k
        u += b * (cmd.pop(0) - u)  # the applied torque: delayed, lagged
        q = u  # the next reading: the link at rest + tau / k
        if abs(q) > 1.0:
            return True
    return False


def test_the_bound_is_where_the_stepped_loop_starts_to_grow():
    for kw in ({}, {"fc": 150.0, "delay": 0, "fb": math.inf}, {"fc": 10.0, "delay": 2}):
        fb = kw.get("fb", 500.0)
        bound = vl.loop_bound(1e-3, kw.get("fc", 25.0), kw.get("delay", 1), fb)
        step = {k: v for k, v in kw.items() if k != "fb"} | ({"fb": 1e9} if math.isinf(fb) else {"fb": fb})
        assert not _diverges(0.97 * bound, **step) and _diverges(1.03 * bound, **step), kw
    # without delay and lag the crossover is at the Nyquist rate: dt (2 - a) / (2 a) in closed form
    a = 1 - math.exp(-2 * math.pi * 150.0 * 1e-3)
    assert vl.loop_bound(1e-3, 150.0) == pytest.approx(1e-3 * (2 - a) / (2 * a), rel=1e-4)


def test_a_damping_the_estimate_cannot_carry_is_refused_in_one_line():
    from lfd.composition import compose_checked

    for ok in ([], ["controller=cartesian_impedance"], ["controller=variable_impedance"], ["robot=ur5e"]):
        compose_checked(ok)  # the built-in laws are inside the bound
    with pytest.raises(ConfigError) as e:
        compose_checked(["controller=cartesian_impedance", "controller.pos_damping=150"])
    msg = str(e.value)
    assert "\n" not in msg and "unstable loop" in msg and "velocity_filter_hz=25" in msg and "joint_" in msg
    # a slower filter carries more damping (the bound grows as the cutoff falls)
    compose_checked(
        ["controller=cartesian_impedance", "controller.pos_damping=150", "controller.velocity_filter_hz=10"]
    )


def test_the_cartesian_default_keeps_the_rule_at_home_on_every_built_in_arm():
    from lfd.registry import build

    for robot in ("gen3", "panda", "ur5e"):
        cfg = lfd.compose([f"robot={robot}", "controller=cartesian_impedance"])
        r = build("robot", cfg.robot)
        g, _, _ = vl.loop_gain_along(cfg, r, np.asarray(r.home, float)[None])
        assert g <= 1 / vl.GAIN_MARGIN, (robot, g)
        cfg80 = lfd.compose([f"robot={robot}", "controller=cartesian_impedance", "controller.pos_damping=80"])
        assert vl.loop_gain_along(cfg80, r, np.asarray(r.home, float)[None])[0] > g  # the old default: closer
