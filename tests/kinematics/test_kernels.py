"""Fused kernel, Hessian, SPD solve, torch so3 log and cost gradients against independent references."""

import numpy as np
import pytest
import torch

from tests.kinematics.conftest import pin_q, random_q


def _J(robot, q):
    k = robot.kernel
    R, p, z, o = k.fk(q)
    return k.jacobian(z, o, p)


def test_fused_fk_jacobian_match_pinocchio(robot, pin_model):
    import pinocchio as pin

    data = pin_model.createData()
    fid = pin_model.getFrameId("tool_frame")
    q = random_q(robot, 16, seed=4)
    k = robot.kernel
    R, p, z, o = k.fk(torch.as_tensor(q))
    J = k.jacobian(z, o, p)
    for b in range(len(q)):
        qp = pin_q(pin_model, q[b])
        pin.framesForwardKinematics(pin_model, data, qp)
        np.testing.assert_allclose(R[b].numpy(), data.oMf[fid].rotation, atol=1e-12)
        np.testing.assert_allclose(p[b].numpy(), data.oMf[fid].translation, atol=1e-12)
        Jp = pin.computeFrameJacobian(pin_model, data, qp, fid, pin.LOCAL_WORLD_ALIGNED)
        np.testing.assert_allclose(J[b].numpy(), Jp, atol=1e-12)


def test_hessian_matches_finite_differences_and_pinocchio(robot, pin_model):
    import pinocchio as pin

    q = torch.as_tensor(random_q(robot, 6, seed=5))
    H = robot.kernel.hessian(_J(robot, q))
    assert H.shape == (6, 6, 7, 7)
    eps = 1e-6
    for j in range(7):
        dq = torch.zeros(7, dtype=torch.float64)
        dq[j] = eps
        fd = (_J(robot, q + dq) - _J(robot, q - dq)) / (2 * eps)
        torch.testing.assert_close(H[..., j], fd, atol=1e-8, rtol=0)
    # Pinocchio's joint kinematic Hessian of the last joint frame (LOCAL_WORLD_ALIGNED, columns are
    # the angular parts only at the joint origin): compare the angular block, which is frame-point free
    data = pin_model.createData()
    for b in range(2):
        qp = pin_q(pin_model, q[b].numpy())
        pin.computeJointJacobians(pin_model, data, qp)
        pin.computeJointKinematicHessians(pin_model, data, qp)
        Hp = np.asarray(pin.getJointKinematicHessian(pin_model, data, 7, pin.LOCAL_WORLD_ALIGNED))
        # the returned (6, 7, 7) array's memory holds [j, i, row] (Fortran order)
        Hp = Hp.ravel(order="K").reshape(7, 7, 6).transpose(2, 1, 0)  # -> [row, i, j] = dJ_i/dq_j
        np.testing.assert_allclose(H[b, 3:].numpy(), Hp[3:], atol=1e-10)


@pytest.mark.parametrize("unrolled", [False, True])
def test_spd_solve_logdet(robot, unrolled):
    from lfd.kinematics.chain_kernel import spd_solve_logdet

    q = torch.as_tensor(random_q(robot, 8, seed=6))
    J = _J(robot, q)
    A = J @ J.transpose(1, 2)
    X, ld = spd_solve_logdet(A, J, unrolled=unrolled)
    torch.testing.assert_close(X, torch.linalg.solve(A, J), atol=1e-8, rtol=1e-8)
    torch.testing.assert_close(ld, torch.logdet(A), atol=1e-6, rtol=0)


def test_torch_so3_log_exp_match_numpy():
    from lfd.geometry import so3
    from lfd.geometry.torch_so3 import so3_exp, so3_log

    rng = np.random.default_rng(0)
    axes = rng.normal(size=(400, 3))
    axes /= np.linalg.norm(axes, axis=1, keepdims=True)
    ang = np.concatenate([rng.uniform(0, np.pi, 300), np.pi - np.logspace(-9, -1, 50), np.logspace(-10, -2, 50)])
    w = axes * ang[:, None]
    R = so3.so3_exp(w)
    np.testing.assert_allclose(so3_exp(torch.as_tensor(w)).numpy(), R, atol=1e-12)
    r = so3_log(torch.as_tensor(R)).numpy()
    # compare as rotations (a rotation vector at pi is defined up to sign)
    np.testing.assert_allclose(so3.so3_exp(r), R, atol=1e-9)
    np.testing.assert_allclose(np.linalg.norm(r, axis=1), ang, atol=1e-7)
    np.testing.assert_allclose(r[:300], w[:300], atol=1e-9)


COSTS = [
    {"name": "manipulability"},
    {"name": "log_manipulability"},
    {"name": "joint_limits"},
    {"name": "sum", "terms": [{"name": "manipulability", "weight": 100.0}, {"name": "joint_limits", "weight": 2.0}]},
]


@pytest.mark.parametrize("section", COSTS, ids=lambda s: s["name"])
def test_cost_gradient_matches_finite_differences(robot, section):
    from lfd.kinematics.chain_kernel import spd_solve_logdet
    from lfd.kinematics.costs import make_cost

    cost = make_cost(section, robot)
    k = robot.kernel

    def hg(q):
        J = _J(robot, q)
        K, ld = spd_solve_logdet(J @ J.transpose(1, 2), J)
        return cost.value_grad(q, J, k.hessian(J), K, ld)

    q = torch.as_tensor(random_q(robot, 5, seed=7))
    h, g = hg(q)
    eps = 1e-6
    fd = torch.stack(
        [(hg(q + eps * e)[0] - hg(q - eps * e)[0]) / (2 * eps) for e in torch.eye(7, dtype=torch.float64)], -1
    )
    torch.testing.assert_close(g, fd, atol=1e-6 * max(1.0, float(g.abs().max())), rtol=1e-6)
    assert float(g.abs().max()) > 0


def test_manipulability_value_is_minus_det(robot):
    from lfd.kinematics.chain_kernel import spd_solve_logdet
    from lfd.kinematics.costs import make_cost

    cost = make_cost({"name": "manipulability", "weight": 1.0}, robot)
    q = torch.as_tensor(random_q(robot, 3, seed=8))
    J = _J(robot, q)
    K, ld = spd_solve_logdet(J @ J.transpose(1, 2), J)
    h, _ = cost.value_grad(q, J, robot.kernel.hessian(J), K, ld)
    torch.testing.assert_close(h, -torch.det(J @ J.transpose(1, 2)), atol=1e-12, rtol=1e-9)


def test_sum_terms_validated_through_registry():
    import lfd.kinematics.costs  # noqa: F401
    from lfd import registry
    from lfd.errors import ConfigError

    with pytest.raises(ConfigError, match=r"cost\.terms\[1\]\.name='manip'"):
        registry.validate_section("cost", {"name": "sum", "terms": [{"name": "none"}, {"name": "manip"}]})
    with pytest.raises(ConfigError, match=r"cost\.terms\[0\]\.wieght"):
        registry.validate_section("cost", {"name": "sum", "terms": [{"name": "manipulability", "wieght": 1}]})
    with pytest.raises(ConfigError, match=r"cost\.terms\[0\]\.weight"):
        registry.validate_section("cost", {"name": "sum", "terms": [{"name": "joint_limits", "weight": -1}]})
