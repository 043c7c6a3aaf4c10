"""The default solve (the NumPy backend; with gn_stride a step every gn_stride-th sample) agrees with
the torch eager backend's solve (one step per sample)."""

import numpy as np

from lfd.geometry.so3 import so3_log
from lfd.kinematics.backend_torch import TorchEager
from lfd.kinematics.costs import make_cost
from lfd.kinematics.pmp import PMPParams, PMPSolver
from lfd.placement.optimisers import GridOptimiser, GridParams
from lfd.placement.problem import base_matrix
from lfd.testing.placement import synthetic_reference
from lfd.types import Reference


def _ref(n):
    r = synthetic_reference(duration=25.0)
    return Reference(t=r.t[:n], p=r.p[:n], R=r.R[:n], d=r.d[:n], cov=r.cov[:n])


def test_every_sample_solve_equals_the_reference_path(robot):
    ref = _ref(201)
    # reachable, reachable, and one held (too far from the first pose)
    T = base_matrix(np.array([[-0.45, -0.2, 0.4], [0.33, -0.56, 2.04], [-1.9, 0.0, 0.0]]), -0.05)
    cost = make_cost({"name": "manipulability"}, robot)
    fast = PMPSolver(PMPParams(gn_stride=1))
    slow = PMPSolver(PMPParams(gn_stride=1)).with_backend("torch")
    a, b = fast.solve(robot, cost, T, ref), slow.solve(robot, cost, T, ref)
    assert a.stats == b.stats == {"held": 1} and a.robot_steps == b.robot_steps
    for name in ("q", "qd", "err_pos", "err_rot", "manipulability", "cost", "q0", "vel_saturated"):
        np.testing.assert_allclose(getattr(a, name), getattr(b, name), rtol=1e-9, atol=1e-11, err_msg=name)
    np.testing.assert_array_equal(a.limit_hit, b.limit_hit)


def test_stride_two_agrees_with_a_step_per_sample(robot):
    ref = _ref(401)
    # three reachable bases and one held (too far from the first pose)
    T = base_matrix(np.array([[-0.45, -0.2, 0.4], [-0.4, 0.2, -0.4], [0.33, -0.56, 2.04], [-1.9, 0.0, 0.0]]), -0.05)
    cost = make_cost({"name": "manipulability"}, robot)
    one = PMPSolver(PMPParams(gn_stride=1)).solve(robot, cost, T, ref)
    two = PMPSolver(PMPParams(gn_stride=2)).solve(robot, cost, T, ref)
    assert two.q.shape == one.q.shape and two.err_pos.shape == one.err_pos.shape
    assert two.stats == one.stats == {"held": 1} and two.robot_steps < 0.6 * one.robot_steps
    for r in (one, two):
        e_p, e_r = r.error_max()
        assert np.all(e_p[:3] <= 1e-4) and np.all(np.degrees(e_r[:3]) <= 0.05) and not r.limit_hit.any()
    assert np.abs(two.q - one.q).max() < 0.02
    np.testing.assert_allclose(two.manipulability.mean(1), one.manipulability.mean(1), rtol=2e-3)
    np.testing.assert_array_equal(two.q[3], one.q[3])  # held: the same posture throughout
    np.testing.assert_allclose(two.err_pos[3], one.err_pos[3], atol=1e-12)
    # the samples in between: a cubic through the 4 nearest steps' postures, tracked as well as the
    # step samples; their errors those of that posture (checked through the independent pk
    # forward kinematics)
    w = np.array([-1.0, 9.0, 9.0, -1.0]) / 16  # the cubic's midpoint weights on a uniform grid
    j = np.arange(5, 396, 2)  # samples in between with two steps on either side
    want = sum(wi * two.q[:, j + d] for wi, d in zip(w, (-3, -1, 1, 3)))
    np.testing.assert_allclose(two.q[:, j], want, atol=1e-12)
    assert two.err_pos[:3, 1::2].max() <= 1.5 * two.err_pos[:3, ::2].max()
    T_S_E = robot.fk(two.q[:, 1:-1:2].reshape(-1, 7)).numpy().reshape(4, -1, 4, 4)
    T_R_E = T[:, None] @ T_S_E
    np.testing.assert_allclose(
        two.err_pos[:, 1:-1:2], np.linalg.norm(T_R_E[..., :3, 3] - ref.p[1:-1:2], axis=-1), atol=1e-12
    )
    R_err = np.swapaxes(T_R_E[..., :3, :3], -1, -2) @ ref.R[1:-1:2]
    np.testing.assert_allclose(
        two.err_rot[:, 1:-1:2], np.linalg.norm(so3_log(R_err.reshape(-1, 3, 3)), axis=-1).reshape(4, -1), atol=1e-9
    )


def test_stride_two_picks_the_same_grid_base(robot):
    ref = _ref(301)
    bases, _ = GridOptimiser(GridParams()).grid_bases(ref.p[:, :2].mean(0))
    T = base_matrix(bases, -0.05)
    cost = make_cost({"name": "manipulability"}, robot)
    d = np.linalg.norm(bases[:, None, :2] - np.concatenate([np.zeros((1, 2)), ref.p[:, :2]])[None], axis=-1).min(1)
    scores = []
    for stride in (1, 2):
        r = PMPSolver(PMPParams(gn_stride=stride)).solve(robot, cost, T, ref)
        e_p, e_r = r.error_max()
        ok = (e_p <= 1e-3) & (np.degrees(e_r) <= 0.5) & ~r.limit_hit & (d >= 0.2)
        scores.append(np.where(ok, r.manipulability.mean(1), np.nan))
    assert np.array_equal(np.isnan(scores[0]), np.isnan(scores[1]))
    assert int(np.nanargmax(scores[0])) == int(np.nanargmax(scores[1]))
    np.testing.assert_allclose(scores[1], scores[0], rtol=2e-3)


def test_large_batches_take_the_torch_step_with_the_same_results(robot, monkeypatch):
    from lfd.kinematics import pmp

    ref = _ref(101)
    T = base_matrix(np.array([[-0.45, -0.2, 0.4], [0.33, -0.56, 2.04], [-1.9, 0.0, 0.0]]), -0.05)
    cost = make_cost({"name": "manipulability"}, robot)
    small = PMPSolver(PMPParams()).solve(robot, cost, T, ref)
    calls = []
    monkeypatch.setattr(pmp, "NUMPY_MAX_B", 1)  # every batch here counts as a large one now
    monkeypatch.setattr(TorchEager, "step", lambda self, *a, _f=TorchEager.step: calls.append(1) or _f(self, *a))
    large = PMPSolver(PMPParams()).solve(robot, cost, T, ref)
    assert calls  # the torch step ran
    for name in ("q", "err_pos", "err_rot", "manipulability", "cost"):
        np.testing.assert_allclose(getattr(large, name), getattr(small, name), rtol=1e-9, atol=1e-11, err_msg=name)


def test_held_candidates_errors_are_those_of_their_posture(robot):
    """A held candidate (too far from the first pose) keeps its posture; its errors at every sample are
    those of that posture's tool pose to the sample's target (the independent pk forward kinematics
    and the SO(3) log of the error rotation)."""
    ref = _ref(201)
    T = base_matrix(np.array([[-0.45, -0.2, 0.4], [-1.9, 0.0, 0.0], [1.2, 1.5, -2.0]]), -0.05)
    cost = make_cost({"name": "manipulability"}, robot)
    r = PMPSolver(PMPParams()).solve(robot, cost, T, ref)
    assert r.stats == {"held": 2}
    for b in (1, 2):
        np.testing.assert_array_equal(r.q[b], np.broadcast_to(r.q0[b], r.q[b].shape))
        T_R_E = T[b] @ robot.fk(r.q0[b][None]).numpy()[0]
        np.testing.assert_allclose(r.err_pos[b], np.linalg.norm(ref.p - T_R_E[:3, 3], axis=-1), rtol=1e-12, atol=1e-14)
        want = np.linalg.norm(so3_log(np.swapaxes(T_R_E[:3, :3], 0, 1)[None] @ ref.R), axis=-1)
        np.testing.assert_allclose(r.err_rot[b], want, rtol=1e-9, atol=1e-12)
        assert r.err_pos[b].min() > 0.05  # (held because it is far off)
