"""PMP solver: convergence, tracking, limits, unreachable targets (eager mode: no compile in tests)."""

import numpy as np
import pytest

from lfd.kinematics.costs import make_cost
from lfd.kinematics.pmp import PMPParams, PMPSolver
from lfd.testing.placement import synthetic_reference
from lfd.types import Reference


def base(x, y, z=-0.05, yaw=0.0):
    T = np.eye(4)
    c, s = np.cos(yaw), np.sin(yaw)
    T[:3, :3] = [[c, -s, 0], [s, c, 0], [0, 0, 1]]
    T[:3, 3] = [x, y, z]
    return T


def static_reference(p, yaw=0.3, duration=0.5):
    from lfd.geometry.so3 import rot_z

    t = np.arange(int(duration * 100) + 1) / 100
    R = np.repeat((rot_z(yaw) @ np.diag([1.0, -1, -1]))[None], len(t), 0)
    return Reference(
        t=t,
        p=np.repeat(np.asarray(p, float)[None], len(t), 0),
        R=R,
        d=np.full(len(t), 0.05),
        cov=np.zeros((len(t), 7, 7)),
    )


def solver(**kw):
    kw.setdefault("compile", False)
    return PMPSolver(PMPParams(**kw))


@pytest.mark.parametrize("stride", [1, 2])
def test_converges_on_reachable_static_targets(robot, stride):
    ref = static_reference([0.05, -0.03, 0.12])
    bases = np.stack([base(-0.5, 0.0), base(-0.3, 0.4, yaw=-0.9), base(0.45, 0.1, yaw=np.pi)])
    # the cost's null-space motion (still at its speed cap here) leaves a task error second order
    # in the step: 4x with a step every 2nd sample
    tol = 1e-5 * stride**2
    for ff in (True, False):  # with and without the feedforward extension (static: identical law)
        r = solver(feedforward=ff, gn_stride=stride).solve(
            robot, make_cost({"name": "manipulability"}, robot), bases, ref
        )
        assert np.all(r.converge_err_pos < 1e-4) and np.all(r.converge_err_rot < 1e-4)
        assert np.all(r.err_pos[:, -1] < tol) and not r.limit_hit.any()
        # the solution really reaches the target: check with the independent pk path
        T_R_G = np.eye(4)
        T_R_G[:3, :3], T_R_G[:3, 3] = ref.R[0], ref.p[0]
        T_S_E = robot.fk(r.q[:, -1]).numpy()
        np.testing.assert_allclose(bases @ T_S_E, np.broadcast_to(T_R_G, (3, 4, 4)), atol=tol)


def test_tracks_moving_reference_within_limits(robot):
    ref = synthetic_reference(duration=25.0)
    n = 401  # the first 4 s (speeds up to ~0.07 m/s)
    ref = Reference(t=ref.t[:n], p=ref.p[:n], R=ref.R[:n], d=ref.d[:n], cov=ref.cov[:n])
    bases = np.stack([base(-0.5, 0.0), base(-0.4, 0.3, yaw=-0.6)])
    r = solver().solve(robot, make_cost({"name": "manipulability"}, robot), bases, ref)
    e_p, e_r = r.error_max(transient_s=0.0)
    assert np.all(e_p <= 1e-3) and np.all(np.degrees(e_r) <= 0.5)
    assert np.all(r.q >= robot.q_lower - 1e-12) and np.all(r.q <= robot.q_upper + 1e-12)
    assert np.all(np.abs(r.qd) <= robot.qd_max * (1 + 1e-9))
    assert r.q.shape == (2, n, 7) and r.manipulability.shape == (2, n)
    assert np.all(r.manipulability > 0.01)


def test_cost_raises_manipulability_and_k_h_zero_is_no_cost(robot):
    ref = synthetic_reference(duration=4.0)
    bases = base(-0.5, 0.0)[None].repeat(2, 0)
    s = solver(converge_s=1.0)
    r = s.solve(robot, make_cost({"name": "manipulability"}, robot), bases, ref, k_h_scale=np.array([1.0, 0.0]))
    r0 = solver(converge_s=1.0).solve(robot, make_cost({"name": "none"}, robot), bases[:1], ref)
    np.testing.assert_allclose(r.q[1], r0.q[0], atol=1e-12)  # k_h = 0 reproduces cost=none
    assert r.manipulability[0].mean() > r.manipulability[1].mean() * 1.01


def test_joint_position_and_velocity_limits_enforced():
    from lfd.kinematics.robot import load_robot

    # tight continuous-joint limits and slow joints: the solver must clamp and report, not violate
    robot = load_robot({"continuous_limit": 3.3, "velocity_scale": 0.3})
    ref = static_reference([0.05, 0.45, 0.10], yaw=2.5, duration=1.0)
    bases = np.stack([base(-0.5, 0.0), base(-0.5, 0.0, yaw=2.0)])
    # hold_unreachable=0: track even though the first pose is not reached after the convergence phase
    r = solver(converge_s=0.5, hold_unreachable=0.0).solve(robot, make_cost({"name": "none"}, robot), bases, ref)
    assert np.all(r.q >= robot.q_lower - 1e-12) and np.all(r.q <= robot.q_upper + 1e-12)
    assert np.all(np.abs(r.qd) <= robot.qd_max * (1 + 1e-9))
    assert r.vel_saturated.max() > 0  # far target: velocities were limited
    assert r.limit_hit.any()


def test_unreachable_reference_is_reported_not_a_crash(robot):
    ref = static_reference([0.0, 0.0, 0.1])
    bases = np.stack([base(-2.5, 0.0), base(-0.5, 0.0)])
    r = solver(converge_s=1.0).solve(robot, make_cost({"name": "manipulability"}, robot), bases, ref)
    assert np.all(np.isfinite(r.q)) and np.all(np.isfinite(r.err_pos))
    assert r.err_pos[0].min() > 0.5 and r.err_pos[1, -1] < 1e-4


def test_unreachable_candidates_are_held_and_the_others_unchanged(robot):
    ref = synthetic_reference(duration=25.0)
    ref = Reference(t=ref.t[:101], p=ref.p[:101], R=ref.R[:101], d=ref.d[:101], cov=ref.cov[:101])
    bases = np.stack([base(-0.5, 0.0), base(-2.5, 0.0), base(-0.4, 0.3, yaw=-0.6)])
    cost = make_cost({"name": "manipulability"}, robot)
    held = solver(converge_s=1.0).solve(robot, cost, bases, ref)
    full = solver(converge_s=1.0, hold_unreachable=0.0).solve(robot, cost, bases, ref)
    assert held.stats == {"held": 1} and held.robot_steps < full.robot_steps
    for name in ("q", "qd", "err_pos", "err_rot", "manipulability", "cost"):  # tracked ones: the same numbers
        np.testing.assert_allclose(getattr(held, name)[[0, 2]], getattr(full, name)[[0, 2]], rtol=1e-12, atol=1e-12)
    assert np.all(held.q[1] == held.q0[1]) and np.all(held.qd[1] == 0)
    # its errors are those of holding q0 (independent pk FK), far beyond any feasibility threshold
    T_R_E = bases[1] @ robot.fk(held.q0[1:2]).numpy()[0]
    np.testing.assert_allclose(held.err_pos[1], np.linalg.norm(ref.p - T_R_E[:3, 3], axis=1), rtol=1e-9)
    assert held.error_max()[0][1] > 0.5 and full.error_max()[0][1] > 0.5


def test_bad_reference_is_one_line_error(robot):
    from lfd.errors import InputError

    ref = static_reference([0.0, 0.0, 0.1])
    ref.p[3, 1] = np.nan
    with pytest.raises(InputError, match=r"reference\.p"):
        solver().solve(robot, make_cost({"name": "none"}, robot), base(-0.5, 0)[None], ref)


def test_k_h_scale_of_the_wrong_length_is_one_line_error(robot):
    from lfd.errors import InputError

    bases = np.stack([base(-0.5, 0.0), base(-0.4, 0.3)])
    with pytest.raises(InputError, match=r"k_h_scale has shape \(3,\); expected \(2,\), one per base"):
        solver().solve(
            robot, make_cost({"name": "none"}, robot), bases, static_reference([0.0, 0.0, 0.1]), k_h_scale=np.ones(3)
        )


def test_substeps_follow_max_dt():
    s = solver(law="pmp", substeps=2, max_dt=0.0025)
    assert s.substeps_for(np.arange(10) * 0.01) == 4
    assert s.substeps_for(np.arange(10) * 0.002) == 2
    g = solver(law="gauss_newton", gn_max_dt=0.02)  # one correction per sample up to 50 Hz
    assert g.substeps_for(np.arange(10) * 0.01) == 1
    assert g.substeps_for(np.arange(10) * 0.05) == 3


@pytest.mark.slow
def test_compiled_step_matches_eager(robot):
    """torch.compile (inductor) gives the eager result (about 60 s cold, ~10 s with the disk cache)."""
    ref = synthetic_reference(duration=0.3)
    bases = np.stack([base(-0.5, 0.0), base(-0.4, 0.3, yaw=-0.6), base(0.5, 0.2, yaw=3.0)])
    cost = make_cost({"name": "manipulability"}, robot)
    a = solver(compile=False, converge_s=0.2).solve(robot, cost, bases, ref)
    b = solver(compile=True, converge_s=0.2).solve(robot, cost, bases, ref)
    np.testing.assert_allclose(b.q, a.q, atol=1e-9)
    np.testing.assert_allclose(b.manipulability, a.manipulability, rtol=1e-9)
