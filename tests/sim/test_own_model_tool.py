"""The own model's tool pose and Jacobian reuse the kinematics of a bias() at the same joints, and only then."""

import numpy as np

from lfd.kinematics.robot import load_robot
from lfd.sim.own_model import OwnModel


def test_tool_after_bias_and_after_pose_at_other_joints_is_the_fresh_one():
    fresh, own = OwnModel(), OwnModel()
    rng = np.random.default_rng(1)
    out = np.zeros(7)
    for _ in range(3):
        q = load_robot().home + rng.uniform(-0.5, 0.5, 7)
        fresh.q[:] = own.q[:] = q
        own.bias(rng.uniform(-1, 1, 7), None, out)  # then the tool at the same q: reused
        T, J = own()
        T0, J0 = fresh()
        np.testing.assert_allclose(T, T0, atol=1e-15)
        np.testing.assert_allclose(J, J0, atol=1e-15)
        own.q[:] = q + 0.1  # the pose at other joints, then the tool there: recomputed
        own.pose()
        fresh.q[:] = q + 0.1
        np.testing.assert_allclose(own()[1], fresh()[1], atol=1e-15)
