"""PMP with one reference per candidate: a batched solve (candidate b tracking reference b from base b) gives
what B separate solves give, on every path (NumPy step, torch step, held candidates, strided steps)."""

import dataclasses

import numpy as np
import pytest

from lfd.errors import InputError
from lfd.geometry.so3 import rot_z
from lfd.kinematics import pmp
from lfd.kinematics.costs import make_cost
from lfd.kinematics.pmp import PMPParams, PMPSolver
from lfd.testing.placement import synthetic_reference

# separate and batched solves differ only by float rounding in the batched products
Q_TOL = 1e-9  # rad
ERR_TOL = 1e-10  # m / rad


def base(x, y, z=-0.05, yaw=0.0):
    T = np.eye(4)
    T[:3, :3] = rot_z(yaw)
    T[:3, 3] = [x, y, z]
    return T


def moved(ref, dx, dy, yaw):
    """The reference moved rigidly in {R} (a new situation's reference; not one of the others)."""
    Rz = rot_z(yaw)
    return dataclasses.replace(ref, p=ref.p @ Rz.T + [dx, dy, 0.0], R=Rz @ ref.R)


def solver(**kw):
    return PMPSolver(PMPParams(compile=False, **kw))


@pytest.fixture(scope="module")
def batch():
    ref = synthetic_reference(duration=15.0, rate=20.0)
    refs = [
        moved(ref, 0.02, -0.01, 0.26),
        moved(ref, -0.015, 0.02, -0.26),
        ref,
        moved(ref, 3.0, 0.0, 0.0),
    ]  # the last: 3 m away, held after the convergence phase
    bases = [base(-0.5, 0.0), base(-0.48, 0.03, yaw=0.1), base(-0.3, 0.4, yaw=-0.9), base(-0.5, 0.0)]
    return refs, np.stack(bases)


def assert_same(batched, separate):
    for b, one in enumerate(separate):
        np.testing.assert_allclose(batched.q[b], one.q[0], atol=Q_TOL, rtol=0)
        np.testing.assert_allclose(batched.q0[b], one.q0[0], atol=Q_TOL, rtol=0)
        for name in ("err_pos", "err_rot"):
            np.testing.assert_allclose(getattr(batched, name)[b], getattr(one, name)[0], atol=ERR_TOL, rtol=0)
        assert batched.limit_hit[b] == one.limit_hit[0]
        np.testing.assert_allclose(batched.error_max()[0][b], one.error_max()[0][0], atol=ERR_TOL, rtol=0)


@pytest.mark.parametrize("path", ["numpy", "torch", "strided"])
def test_batched_references_equal_separate_solves(robot, batch, path, monkeypatch):
    refs, bases = batch
    if path == "torch":  # the torch step (what runs above NUMPY_MAX_B candidates)
        monkeypatch.setattr(pmp, "NUMPY_MAX_B", 0)
    s = solver(gn_stride=2 if path == "strided" else 1)
    cost = make_cost({"name": "manipulability"}, robot)
    q_init = robot.home + 0.1
    batched = s.solve(robot, cost, bases, refs, q_init=q_init)
    separate = [s.solve(robot, cost, bases[b : b + 1], r, q_init=q_init) for b, r in enumerate(refs)]
    assert batched.stats == {"held": 1} and all(one.stats == {} for one in separate[:3])
    assert_same(batched, separate)
    # the candidates really follow different references: each tool path on its own, cm off the others'
    assert np.all(batched.error_max()[0][:3] < 1e-4)
    for b in range(3):
        p_E = (bases[b] @ robot.fk(batched.q[b]).numpy())[:, :3, 3]
        assert np.abs(p_E - refs[b].p).max() < 1e-4
        assert all(np.abs(p_E - refs[o].p).max() > 0.01 for o in range(3) if o != b)


def test_one_reference_per_candidate_equals_the_shared_reference(robot, batch):
    refs, bases = batch
    s = solver()
    cost = make_cost({"name": "manipulability"}, robot)
    shared = s.solve(robot, cost, bases[:3], refs[2])
    each = s.solve(robot, cost, bases[:3], [refs[2]] * 3)
    np.testing.assert_allclose(each.q, shared.q, atol=Q_TOL, rtol=0)
    np.testing.assert_allclose(each.err_pos, shared.err_pos, atol=ERR_TOL, rtol=0)


def test_per_candidate_references_must_match_the_batch(robot, batch):
    refs, bases = batch
    s = solver(converge_s=0.2)
    cost = make_cost({"name": "none"}, robot)
    with pytest.raises(InputError, match=r"^solver: 3 references for 4 candidate bases; expected one each$"):
        s.solve(robot, cost, bases, refs[:3])
    other = dataclasses.replace(refs[1], t=refs[1].t * 1.5)
    with pytest.raises(InputError, match=r"reference\[1\]\.t: expected the time grid of reference\[0\]"):
        s.solve(robot, cost, bases[:2], [refs[0], other])
    bad = dataclasses.replace(refs[1], p=refs[1].p[:-1])
    with pytest.raises(InputError, match=r"reference\[1\]\.p: expected finite array of shape"):
        s.solve(robot, cost, bases[:2], [refs[0], bad])


@pytest.mark.slow
def test_the_compiled_step_takes_per_candidate_references(robot, batch):
    """The compiled step reads targets in {S} as the eager ones do: one reference per candidate too."""
    refs, bases = batch
    s = PMPSolver(PMPParams(compile=True, converge_s=0.2))
    cost = make_cost({"name": "manipulability"}, robot)
    if s.picker(robot, cost)(2).name != "compiled":
        pytest.skip("no torch.compile on this machine (the step falls back to eager)")
    a = s.solve(robot, cost, bases[:2], refs[:2])
    b = solver(converge_s=0.2).solve(robot, cost, bases[:2], refs[:2])
    np.testing.assert_allclose(a.q, b.q, atol=1e-9)
