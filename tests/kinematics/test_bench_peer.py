"""The benchmark's Pinocchio + NumPy peer computes the same PMP step as the batched torch step."""
import numpy as np
import torch

from benchmarks.bench_kinematics import PinocchioStep, _targets
from lfd.kinematics.costs import make_cost
from lfd.kinematics.pmp import PMPParams, StepFunction
from lfd.testing.placement import synthetic_reference


def test_peer_step_equals_batched_step(robot):
    params = PMPParams(compile=False, law="pmp")  # the peer implements the paper's law
    cost = make_cost({"name": "manipulability"}, robot)
    ref = synthetic_reference(duration=1.0)
    bases = np.array([[-0.5, 0.0, 0.1], [-0.3, 0.4, -1.0], [0.5, 0.2, 2.9], [0.0, -0.6, 1.5]])
    T_R_S, T_S_R, T_S_G, v_R, v_S = _targets(robot, bases, ref)
    rng = np.random.default_rng(0)
    q = robot.home + rng.normal(scale=0.2, size=(4, 7))
    f64 = torch.float64
    step = StepFunction(robot, cost, params, compiled=False)
    kh = torch.tensor([1.0, 1.0, 0.0, 3.0], dtype=f64)
    with torch.no_grad():
        out = step(torch.as_tensor(q), torch.as_tensor(T_S_R[:, :3, :3].copy()), torch.as_tensor(T_S_R[:, :3, 3].copy()),
                   torch.as_tensor(ref.R[0]), torch.as_tensor(ref.p[0]), torch.as_tensor(v_R), torch.tensor(0.0025, dtype=f64),
                   torch.tensor(params.k_l, dtype=f64), torch.tensor(params.k_r, dtype=f64), kh, torch.tensor(1.0, dtype=f64))
    peer = PinocchioStep(robot, params, weight=cost.params.weight)
    for b in range(4):
        qn, qd = peer.step(q[b], T_S_G[b], v_S[b], 0.0025, float(kh[b]))
        np.testing.assert_allclose(out[1][b].numpy(), qd, rtol=1e-7, atol=1e-9)
        np.testing.assert_allclose(out[0][b].numpy(), qn, atol=1e-11)
