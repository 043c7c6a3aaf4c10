"""The batch-last kernels (the compiled step's form) compute what the batch-first ones do; run
eagerly here (the compiled step is compared with the eager solver in test_pmp / test_compile_fallback)."""

import numpy as np
import torch

from lfd.geometry.so3 import so3_exp
from lfd.geometry.torch_so3 import so3_log
from lfd.kinematics import chain_kernel as ck
from tests.kinematics.conftest import random_q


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
