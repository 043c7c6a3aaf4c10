"""The Gauss-Newton law (the default) and the paper's first-order PMP law agree: the same joint
solution to within the PMP law's own lag, the same manipulability, both within the tracking limits."""

import numpy as np
import pytest

from lfd.kinematics.costs import make_cost
from lfd.kinematics.pmp import PMPParams, PMPSolver
from lfd.placement.problem import base_matrix
from lfd.testing.placement import synthetic_reference
from lfd.types import Reference


def _ref(n):
    r = synthetic_reference(duration=25.0)
    return Reference(t=r.t[:n], p=r.p[:n], R=r.R[:n], d=r.d[:n], cov=r.cov[:n])


def _both(robot, bases, ref):
    cost = make_cost({"name": "manipulability"}, robot)
    T = base_matrix(bases, -0.05)
    gn = PMPSolver(PMPParams(law="gauss_newton")).solve(robot, cost, T, ref)
    pmp = PMPSolver(PMPParams(law="pmp")).solve(robot, cost, T, ref)
    return gn, pmp


def test_gauss_newton_agrees_with_pmp_on_reachable_bases(robot):
    ref = _ref(201)
    bases = np.array([[-0.45, -0.2, 0.4], [-0.4, 0.2, -0.4], [0.33, -0.56, 2.04]])
    gn, pmp = _both(robot, bases, ref)
    for r in (gn, pmp):
        e_p, e_r = r.error_max()
        assert np.all(e_p <= 1e-3) and np.all(np.degrees(e_r) <= 0.5) and not r.limit_hit.any()
    assert gn.error_max()[0].max() < pmp.error_max()[0].max()  # no attractor lag
    # the null-space drift from home follows a slightly different path (up to ~0.12 rad after the
    # convergence phase), then both settle on the same redundancy: equal postures at the end
    assert np.abs(gn.q - pmp.q).max() < 0.15
    assert np.abs(gn.q[:, -1] - pmp.q[:, -1]).max() < 1e-3
    np.testing.assert_allclose(gn.manipulability.mean(1), pmp.manipulability.mean(1), rtol=0.005)
    assert gn.robot_steps * 4 < pmp.robot_steps  # the point: far fewer steps


@pytest.mark.slow
def test_same_chosen_base_on_the_default_grid(robot):
    from lfd.placement.optimisers import GridOptimiser, GridParams

    ref = _ref(301)
    bases, _ = GridOptimiser(GridParams()).grid_bases(ref.p[:, :2].mean(0))
    gn, pmp = _both(robot, bases, ref)
    d = np.linalg.norm(bases[:, None, :2] - np.concatenate([np.zeros((1, 2)), ref.p[:, :2]])[None], axis=-1).min(1)
    ok = []
    for r in (gn, pmp):
        e_p, e_r = r.error_max()
        ok.append((e_p <= 1e-3) & (np.degrees(e_r) <= 0.5) & ~r.limit_hit & (d >= 0.2))
    score = [np.where(k, r.manipulability.mean(1), np.nan) for k, r in zip(ok, (gn, pmp))]
    i, j = int(np.nanargmax(score[0])), int(np.nanargmax(score[1]))
    assert i == j
    assert abs(score[0][i] - score[1][j]) < 0.005 * score[1][j]
    assert np.sum(ok[0] != ok[1]) <= 2  # feasibility differs at most at the 1 mm border
    both = ok[0] & ok[1]
    assert np.corrcoef(score[0][both], score[1][both])[0, 1] > 0.99
    assert np.abs(gn.q[i] - pmp.q[i]).max() < 0.15 and np.abs(gn.q[i, -1] - pmp.q[i, -1]).max() < 1e-3
