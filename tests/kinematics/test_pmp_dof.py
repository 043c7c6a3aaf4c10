"""PMP on arms of 6 and 7 joints: for a 6-DoF arm the redundancy terms vanish (no null space), for a
7-DoF arm they move the joints without moving the tool; the joint limits hold on each."""

import numpy as np
import pytest

from lfd.kinematics.costs import make_cost
from lfd.kinematics.pmp import PMPParams, PMPSolver
from lfd.kinematics.robot import load_robot
from lfd.testing.placement import synthetic_reference
from lfd.types import Reference


def _base(x, y, z=-0.05):
    T = np.eye(4)
    T[:3, 3] = [x, y, z]
    return T


def _solve(robot, cost, bases, k_h_scale):
    ref = synthetic_reference(duration=3.0)
    n = 101
    ref = Reference(t=ref.t[:n], p=ref.p[:n], R=ref.R[:n], d=ref.d[:n], cov=ref.cov[:n])
    return PMPSolver(PMPParams(compile=False, converge_s=1.0)).solve(
        robot, make_cost(cost, robot), bases, ref, k_h_scale=k_h_scale
    )


@pytest.mark.parametrize("cost", [{"name": "manipulability"}, {"name": "joint_limits"}])
def test_six_dof_has_no_null_space_and_seven_dof_has_one(cost):
    ur5e, panda = load_robot({"name": "ur5e"}), load_robot({"name": "panda"})
    r6 = _solve(ur5e, cost, np.stack([_base(0.55, 0.1)] * 2), np.array([1.0, 0.0]))
    e_p, e_r = r6.error_max(transient_s=0.0)
    assert r6.q.shape[-1] == 6 and np.all(e_p < 1e-3) and np.all(np.degrees(e_r) < 0.5)
    # the cost's term on a 6-DoF arm is projected onto nothing: the joints are those of no cost
    np.testing.assert_allclose(r6.q[0], r6.q[1], atol=1e-9)
    r7 = _solve(panda, cost, np.stack([_base(-0.5, 0.0)] * 2), np.array([1.0, 0.0]))
    e_p, e_r = r7.error_max(transient_s=0.0)
    assert r7.q.shape[-1] == 7 and np.all(e_p < 1e-3) and np.all(np.degrees(e_r) < 0.5)
    assert np.abs(r7.q[0] - r7.q[1]).max() > 1e-5  # the redundancy is used (1e4 x the 6-DoF bound)
    for robot, r in ((ur5e, r6), (panda, r7)):
        assert np.all(r.q >= robot.q_lower - 1e-12) and np.all(r.q <= robot.q_upper + 1e-12)
        assert np.all(np.abs(r.qd) <= robot.qd_max * (1 + 1e-9))


def test_manipulability_gradient_on_six_joints_matches_finite_differences():
    import torch

    robot = load_robot({"name": "ur5e"})
    cost = make_cost({"name": "manipulability"}, robot)
    q = robot.home + np.random.default_rng(0).uniform(-0.3, 0.3, (3, 6))

    def h(qq):
        J = robot.jacobian(qq).numpy()
        return -5000.0 * np.linalg.det(J @ np.swapaxes(J, 1, 2))

    qt = torch.as_tensor(q)
    J = robot.jacobian(qt)
    JJt = J @ J.mT
    H = robot.kernel.hessian(J)  # (B, 6, n, n): H[b, :, i, j] = dJ_i/dq_j
    value, grad = cost.value_grad(qt, J, H, torch.linalg.solve(JJt, J), torch.logdet(JJt))
    np.testing.assert_allclose(np.asarray(value), h(q), rtol=1e-9)
    eps = 1e-6
    fd = np.stack([(h(q + eps * np.eye(6)[j]) - h(q - eps * np.eye(6)[j])) / (2 * eps) for j in range(6)], 1)
    np.testing.assert_allclose(np.asarray(grad), fd, rtol=1e-5, atol=1e-6)
