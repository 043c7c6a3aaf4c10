"""The batch-last kernels (the compiled step's form) compute what the batch-first ones do; run
eagerly here (the compiled step is compared with the eager solver in test_pmp / test_compile_fallback)."""
import numpy as np
import pytest
import torch

from lfd.geometry.so3 import so3_exp
from lfd.geometry.torch_so3 import so3_log
from lfd.kinematics import chain_kernel as ck
from lfd.kinematics.costs import make_cost
from lfd.kinematics.pmp import PMPParams, StepFunction
from tests.kinematics.conftest import random_q

f64 = torch.float64


def test_fk_jacobian_contract_solve_match_batch_first(robot):
    kin = robot.kernel
    q = torch.as_tensor(random_q(robot, 9, seed=3))
    R_E, p_E, z, o = kin.fk(q)
    J = kin.jacobian(z, o, p_E)
    Rb, pb, zb, ob = ck.fk_batch_last(kin, q.T)
    Jb = ck.jacobian_batch_last(zb, ob, pb)
    np.testing.assert_allclose(Rb.permute(2, 0, 1), R_E, atol=1e-14)
    np.testing.assert_allclose(pb.T, p_E, atol=1e-14)
    np.testing.assert_allclose(Jb.permute(2, 0, 1), J, atol=1e-14)
    A = J @ J.transpose(1, 2)
    K, logdet = ck.spd_solve_logdet(A, J)
    Kb, logdet_b = ck.spd_solve_logdet_batch_last(A.permute(1, 2, 0), Jb)
    np.testing.assert_allclose(Kb.permute(2, 0, 1), K, rtol=1e-10, atol=1e-10)
    np.testing.assert_allclose(logdet_b, logdet, rtol=1e-12)
    # the contraction <K, dJ_j> through the lazy stand-in equals the full Hessian's
    H = ck.LazyHessianBatchLast(Jb, Kb)
    full = (K.unsqueeze(-1) * kin.hessian(J)).sum((1, 2))
    np.testing.assert_allclose(H.contract(H.K_first), full, atol=1e-12)
    np.testing.assert_allclose(H.contract(K.clone()), full, atol=1e-12)  # any batch-first K


def test_so3_log_batch_last_near_zero_and_pi():
    rng = np.random.default_rng(1)
    axes = rng.normal(size=(40, 3))
    axes /= np.linalg.norm(axes, axis=1, keepdims=True)
    angles = np.concatenate([[0.0, 1e-8, 1e-3], np.linspace(0.1, 3.0, 20), np.pi - np.logspace(-9, -1, 17)])
    R = torch.as_tensor(so3_exp(axes * angles[:, None]))
    np.testing.assert_allclose(ck.so3_log_batch_last(R.permute(1, 2, 0)).T, so3_log(R), atol=1e-12)


@pytest.mark.parametrize("law", ["pmp", "gauss_newton"])
@pytest.mark.parametrize("cost_name", ["manipulability", "joint_limits"])
def test_step_batch_last_equals_batch_first_step(robot, law, cost_name):
    cost = make_cost({"name": cost_name}, robot)
    step = StepFunction(robot, cost, PMPParams(law=law), compiled=False)
    B = 6
    rng = np.random.default_rng(2)
    q = torch.as_tensor(robot.home + rng.normal(scale=0.4, size=(B, 7)))
    R_SR = torch.as_tensor(so3_exp(rng.normal(size=(B, 3))))
    t_SR = torch.as_tensor(rng.normal(scale=0.3, size=(B, 3)))
    args = (R_SR, t_SR, torch.as_tensor(so3_exp(np.array([3.0, 0.1, 0.0]))), torch.tensor([0.4, 0.1, 0.3], dtype=f64),
            torch.tensor([0.05, 0, 0, 0, 0, 0.2], dtype=f64), torch.tensor(0.01, dtype=f64),
            torch.tensor(400.0, dtype=f64), torch.tensor(100.0, dtype=f64),
            torch.tensor([1.0, 0, 2, 1, 1, 3], dtype=f64), torch.tensor(1.0, dtype=f64))
    with torch.no_grad():
        a = step._step(q, *args)
        b = step._step_batch_last(q, *args)
    assert len(a) == len(b)
    for x, y in zip(a, b):
        assert x.shape == y.shape and x.dtype == y.dtype
        np.testing.assert_allclose(y, x, rtol=1e-11, atol=1e-12)
