"""Safety properties under random inputs (hypothesis): the torque safety filter never leaves its
effort and rate limits, and the PMP solver never leaves the joint position and velocity limits,
for reachable and unreachable references alike."""

from __future__ import annotations

import functools

import numpy as np
from hypothesis import event, given, settings
from hypothesis import strategies as st

import lfd.kinematics.costs  # noqa: F401  (registers the costs for make_cost)
import lfd.kinematics.pmp  # noqa: F401

# ---------------------------------------------------------------------------- torque safety filter
wild = st.one_of(
    st.floats(-1e4, 1e4),
    st.floats(allow_nan=True, allow_infinity=True),
    st.just(np.nan),
    st.just(np.inf),
    st.just(-np.inf),
    st.just(1e308),
    st.just(-1e308),
)


@st.composite
def filter_case(draw):
    n = draw(st.integers(1, 7))
    limit = np.array([draw(st.floats(0.01, 100.0)) for _ in range(n)])
    rate = draw(st.one_of(st.none(), st.floats(1e-3, 1e5), st.lists(st.floats(1e-3, 1e5), min_size=n, max_size=n)))
    dt = draw(st.sampled_from([1e-3, 2e-3, 0.01, 0.1]))
    tau0 = draw(st.one_of(st.none(), st.lists(wild, min_size=n, max_size=n)))
    steps = draw(st.lists(st.lists(wild, min_size=n, max_size=n), min_size=1, max_size=60))
    return n, limit, rate, dt, tau0, np.array(steps, dtype=float)


@settings(max_examples=300, deadline=None)
@given(case=filter_case())
def test_torque_filter_never_exceeds_effort_or_rate(case):
    from lfd.control.safety import TorqueLimitFilter

    n, limit, rate, dt, tau0, cmds = case
    f = TorqueLimitFilter(limit, rate, dt)
    if tau0 is not None:
        f.reset(np.array(tau0, float))
    step = np.full(n, np.inf) if rate is None else np.broadcast_to(np.asarray(rate, float), (n,)) * dt
    prev = f.prev.copy()
    assert np.isfinite(prev).all() and np.all(np.abs(prev) <= limit)
    changed = 0
    for cmd in cmds:
        out = f(cmd.copy())
        assert out.shape == (n,) and np.isfinite(out).all()
        assert np.all(np.abs(out) <= limit), (out, limit)
        assert np.all(np.abs(out - prev) <= step * (1 + 1e-12) + 1e-12), (out, prev, step)
        # a command that is already safe passes unchanged (the filter does not meddle)
        # (inside the window [prev - step, prev + step] as computed, so a rounding at its edge does not count)
        if (
            np.isfinite(cmd).all()
            and np.all(np.abs(cmd) <= limit)
            and np.all((cmd >= prev - step) & (cmd <= prev + step))
        ):
            np.testing.assert_array_equal(out, cmd)
        changed += not np.array_equal(out, cmd)
        prev = out
    s = f.summary()
    assert s["steps"] == len(cmds) and s["interventions"] == changed
    nonfinite = (~np.isfinite(cmds)).sum(0)
    assert s["nonfinite_per_joint"] == nonfinite.tolist()


# ---------------------------------------------------------------------------- PMP joint limits
@functools.cache
def _robot(tight: bool):
    from lfd.kinematics.robot import load_robot

    # tight: continuous joints limited to +-3.3 rad and 30 % of the joint speeds, so clamps happen
    return load_robot({"continuous_limit": 3.3, "velocity_scale": 0.3} if tight else {})


def _base(x, y, yaw, z=-0.05):
    c, s = np.cos(yaw), np.sin(yaw)
    T = np.eye(4)
    T[:3, :3] = [[c, -s, 0], [s, c, 0], [0, 0, 1]]
    T[:3, 3] = [x, y, z]
    return T


@st.composite
def pmp_case(draw):
    from lfd.geometry import random_rotation, so3_exp
    from lfd.types import Reference

    tight = draw(st.booleans())
    robot = _robot(tight)
    seed = draw(st.integers(0, 2**31 - 1))
    rng = np.random.default_rng(seed)
    T = draw(st.integers(3, 15))
    dt = draw(st.sampled_from([0.02, 0.04, 0.1]))
    t = np.arange(T) * dt
    bases = np.stack(
        [_base(*rng.uniform(-1, 1, 2), rng.uniform(-np.pi, np.pi)) for _ in range(draw(st.integers(1, 3)))]
    )
    kind = draw(st.sampled_from(["reachable", "far", "tumbling", "jump"]))
    if kind == "reachable":  # FK of a smooth joint path from the first base: reachable from there
        import torch

        lo, hi = np.maximum(robot.q_lower, -np.pi), np.minimum(robot.q_upper, np.pi)
        q0 = rng.uniform(lo, hi)
        amp = rng.uniform(0, 0.5, 7)
        q = np.clip(q0 + amp * np.sin(2 * np.pi * rng.uniform(0.2, 2.0, 7) * t[:, None]), lo, hi)
        T_S_E = robot.kernel.fk_matrix(torch.as_tensor(q)).numpy()
        T_R_E = bases[0] @ T_S_E
        p, R = T_R_E[:, :3, 3], T_R_E[:, :3, :3]
    elif kind == "far":  # 2.5-4 m away: outside the arm's reach from any candidate
        d = rng.normal(size=3)
        p = np.repeat((d / np.linalg.norm(d) * rng.uniform(2.5, 4.0))[None], T, 0) + 0.01 * rng.normal(size=(T, 3))
        R = np.repeat(random_rotation(rng)[None], T, 0)
    elif kind == "tumbling":  # a new random orientation every sample, position anywhere near
        p = rng.uniform(-0.8, 0.8, (T, 3))
        R = random_rotation(rng, T)
    else:  # a 1 m / 170 deg jump half-way
        p = np.repeat(rng.uniform(-0.5, 0.5, 3)[None], T, 0)
        p[T // 2 :] += [1.0, 0.0, 0.0]
        R = np.repeat(random_rotation(rng)[None], T, 0)
        R[T // 2 :] = R[T // 2 :] @ so3_exp(np.array([0.0, 0.0, np.radians(170)]))
    ref = Reference(t=t, p=p, R=R, d=np.full(T, 0.05), cov=np.zeros((T, 7, 7)))
    cost = draw(
        st.sampled_from(
            [{"name": "manipulability"}, {"name": "joint_limits"}, {"name": "none"}, {"name": "log_manipulability"}]
        )
    )
    params = dict(
        compile=False,
        converge_s=draw(st.sampled_from([0.0, 0.1])),
        converge_dt=0.01,
        max_dt=0.01,
        k_h=draw(st.floats(0.0, 20.0)),
        gains=draw(st.floats(0.2, 5.0)),
        feedforward=draw(st.booleans()),
        project_cost=draw(st.booleans()),
    )
    return robot, bases, ref, cost, params, kind


@settings(max_examples=60, deadline=None)
@given(case=pmp_case())
def test_pmp_never_leaves_joint_position_or_velocity_limits(case):
    from lfd.kinematics.costs import make_cost
    from lfd.kinematics.pmp import PMPParams, PMPSolver

    robot, bases, ref, cost, params, kind = case
    r = PMPSolver(PMPParams(**params)).solve(robot, make_cost(cost, robot), bases, ref)
    B, T = len(bases), len(ref.t)
    event(f"{kind}: position limit hit {bool(r.limit_hit.any())}, velocity saturated {bool(r.vel_saturated.max() > 0)}")
    assert r.q.shape == (B, T, 7) and r.qd.shape == (B, T, 7)
    for name in ("q", "qd", "err_pos", "err_rot", "q0"):
        assert np.isfinite(getattr(r, name)).all(), name
    lo, hi = robot.q_lower, robot.q_upper
    for q in (r.q, r.q0[:, None]):
        assert np.all(q >= lo) and np.all(q <= hi), (kind, q.min((0, 1)) - lo, hi - q.max((0, 1)))
    assert np.all(np.abs(r.qd) <= robot.qd_max * (1 + 1e-9)), kind
    # between samples the joints moved no faster than their limits either (the clamp only shortens steps)
    dq = np.abs(np.diff(r.q, axis=1))
    assert np.all(dq <= robot.qd_max * np.diff(ref.t)[None, :, None] * (1 + 1e-9) + 1e-12), kind
