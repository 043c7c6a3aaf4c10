import numpy as np
import pytest

from lfd.testing.stats import synthetic_trajectories


@pytest.fixture(scope="session")
def trials():
    """4 trials x 600 samples of a pick-and-insert with the gripper pointing down (R ~ diag(1,-1,-1))."""
    return synthetic_trajectories(4, 600, duration=25.0, rng=1)


@pytest.fixture(scope="session")
def random_mixture():
    from lfd.stats.mixture import Mixture

    rng = np.random.default_rng(3)
    K, D = 5, 4
    A = rng.standard_normal((K, D, D))
    covs = A @ np.swapaxes(A, 1, 2) + 0.3 * np.eye(D)
    w = rng.uniform(0.5, 2, K)
    return Mixture(w / w.sum(), rng.standard_normal((K, D)) * 2, covs)
