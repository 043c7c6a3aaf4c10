"""The benchmark's Pinocchio + NumPy peer computes the same PMP step as the solver's NumPy backend."""

import numpy as np

from benchmarks.bench_kinematics import PinocchioStep, _targets
from lfd.kinematics.backend_numpy import NumpyBackend
from lfd.kinematics.costs import make_cost
from lfd.kinematics.pmp import PMPParams
from lfd.testing.placement import synthetic_reference


def test_peer_step_equals_batched_step(robot):
    params = PMPParams(compile=False, law="pmp")  # the peer implements the paper's law
    cost = make_cost({"name": "manipulability"}, robot)
    ref = synthetic_reference(duration=1.0)
    bases = np.array([[-0.5, 0.0, 0.1], [-0.3, 0.4, -1.0], [0.5, 0.2, 2.9], [0.0, -0.6, 1.5]])
    T_R_S, T_S_R, T_S_G, v_R, v_S = _targets(robot, bases, ref)
    rng = np.random.default_rng(0)
    q = robot.home + rng.normal(scale=0.2, size=(4, 7))
    step = NumpyBackend(robot, cost, params)
    kh = np.array([1.0, 1.0, 0.0, 3.0])
    with np.errstate(divide="ignore"):
        out = step.step(
            step.state(q),
            T_S_G[:, :3, 3].T.copy(),
            T_S_G[:, :3, :3].transpose(1, 2, 0).copy(),
            v_S.T.copy(),
            0.0025,
            step.gains(kh),
            1.0,
        )
    out = [x.T for x in out[:2]]
    peer = PinocchioStep(robot, params, weight=cost.params.weight)
    for b in range(4):
        qn, qd = peer.step(q[b], T_S_G[b], v_S[b], 0.0025, float(kh[b]))
        np.testing.assert_allclose(out[1][b], qd, rtol=1e-7, atol=1e-9)
        np.testing.assert_allclose(out[0][b], qn, atol=1e-11)
