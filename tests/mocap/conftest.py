import numpy as np
import pytest

from lfd.testing.mocap import make_recording
from lfd.world.markers import MarkersConfig


@pytest.fixture
def markers():
    return MarkersConfig()


@pytest.fixture
def clean_rec(markers):
    """8 s at 120 Hz, 0.2 mm noise, no dropouts."""
    return make_recording(markers, np.random.default_rng(3), duration=8.0, dropout=0.0)


@pytest.fixture
def noisy_rec(markers):
    """8 s at 120 Hz, 0.2 mm noise, 10 % dropouts."""
    return make_recording(markers, np.random.default_rng(4), duration=8.0, dropout=0.1)


@pytest.fixture
def pose_errors():
    return _pose_errors


def _pose_errors(traj, rec, mask=None):
    """(position error m, rotation error rad) per frame against the recording's ground truth."""
    from lfd.geometry import so3_distance

    T = rec.truth["T_R_G"]
    m = traj.valid if mask is None else mask
    dp = np.linalg.norm(traj.p_R_G[m] - T[m, :3, 3], axis=-1)
    dr = so3_distance(traj.R_R_G[m], T[m, :3, :3])
    return dp, dr
