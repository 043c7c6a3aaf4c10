import numpy as np
import pytest

# register the costs/solver at collection time (the root conftest restores the registry per test)
import lfd.kinematics.costs  # noqa: F401,E402
import lfd.kinematics.pmp  # noqa: F401,E402


@pytest.fixture(scope="session")
def robot():
    from lfd.kinematics.robot import load_robot

    return load_robot()


@pytest.fixture(scope="session")
def pin_model():
    """Pinocchio model of the same URDF (an independent implementation)."""
    import pinocchio as pin

    from lfd.kinematics.robots.gen3 import ASSET

    model = pin.buildModelFromUrdf(str(ASSET))
    return model


def random_q(robot, n, seed=0):
    rng = np.random.default_rng(seed)
    lo = np.maximum(robot.q_lower, -np.pi)
    hi = np.minimum(robot.q_upper, np.pi)
    return rng.uniform(lo, hi, size=(n, 7))


def pin_q(model, q):
    """Our 7 angles -> Pinocchio's configuration (continuous joints as (cos, sin))."""
    import pinocchio as pin

    out = pin.neutral(model)
    for jid in range(1, model.njoints):
        j = model.joints[jid]
        k = jid - 1
        if j.nq == 2:
            out[j.idx_q : j.idx_q + 2] = (np.cos(q[k]), np.sin(q[k]))
        else:
            out[j.idx_q] = q[k]
    return out
