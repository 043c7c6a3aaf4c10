"""Every backend computes the same PMP step (lfd.kinematics.pmp_law on its own arrays and layout):
NumPy batch-last, torch eager batch-first, and the compiled step's batch-last torch form (run
eagerly here; the compiled step itself is compared with the eager solver in test_pmp)."""

import numpy as np
import pytest
import torch

from lfd.geometry.so3 import so3_exp
from lfd.kinematics.backend_numpy import NumpyBackend
from lfd.kinematics.backend_torch import TorchCompiled, TorchEager
from lfd.kinematics.costs import make_cost
from lfd.kinematics.pmp import PMPParams, choose_backend

COSTS = [
    {"name": "manipulability"},
    {"name": "log_manipulability"},
    {"name": "joint_limits"},
    {"name": "none"},
    {"name": "sum", "terms": [{"name": "manipulability"}, {"name": "joint_limits", "weight": 3.0}]},
]
NAMES = ("q", "qd", "err_pos", "err_rot", "manipulability", "cost", "limit_hit", "saturated")


def _state(robot, B, rng):
    q = robot.home + 0.3 * rng.standard_normal((B, 7))
    R_E, p_E = TorchEager(robot, make_cost({"name": "none"}, robot), PMPParams()).fk(q)
    far = np.where(np.arange(B) < B // 2, 1.0, 1e-4)[:, None]  # half of them close: no velocity limit binds
    pG = p_E + 0.01 * far * rng.standard_normal((B, 3))
    RG = so3_exp(0.05 * far * rng.standard_normal((B, 3))) @ R_E
    RG[0] = so3_exp(np.array([0.0, 3.1, 0.0])) @ R_E[0]  # near pi: the full log
    return q, pG, RG, 0.1 * rng.standard_normal((B, 6))


def _steps(robot, cost, P, q, pG, RG, v, kh, dt, ff):
    """The step of each backend on the same state, as batch-first NumPy arrays."""
    t = torch.as_tensor
    nkA = -kh[:, None] * np.ones(7) * (np.asarray(P.gains) if not isinstance(P.gains, float) else P.gains)
    out = {}
    npb = NumpyBackend(robot, cost, P)
    with np.errstate(divide="ignore"):
        r = npb.step(npb.state(q), pG.T.copy(), RG.transpose(1, 2, 0).copy(), v.T.copy(), dt, nkA.T.copy(), ff)
    out["numpy"] = [np.asarray(x).T if np.ndim(x) == 2 else np.asarray(x) for x in r]
    with torch.no_grad():
        r = TorchEager(robot, cost, P).step(t(q), t(pG), t(RG), t(v), dt, t(nkA), ff)
        out["torch"] = [x.numpy() for x in r]
        last = TorchCompiled(robot, cost, P)
        r = TorchCompiled._step_last(
            last,
            t(q.T.copy()),
            t(pG.T.copy()),
            t(RG.transpose(1, 2, 0).copy()),
            t(v.T.copy()),
            torch.tensor(dt, dtype=torch.float64),
            t(nkA.T.copy()),
            ff,
        )
        out["batch_last"] = [x.numpy().T if x.ndim == 2 else x.numpy() for x in r]
    return out


@pytest.mark.parametrize("cost_section", COSTS, ids=lambda c: c["name"])
@pytest.mark.parametrize(
    "options",
    [
        {},
        {"law": "pmp"},
        {"project_cost": False, "cost_limit": False},
        {"law": "pmp", "feedforward": False},
        {"law": "pmp", "gains": [1.0, 0.5, 2.0, 1.0, 0.7, 1.3, 1.0]},
    ],
)
def test_every_backend_computes_the_same_step(robot, cost_section, options):
    rng = np.random.default_rng(3)
    P = PMPParams(**options)
    cost = make_cost(cost_section, robot)
    q, pG, RG, v = _state(robot, 24, rng)
    kh = rng.uniform(0.0, 2.0, 24) * np.where(np.arange(24) < 12, 1.0, 1e-3)
    got = _steps(robot, cost, P, q, pG, RG, v, kh, 0.01, 1.0 if P.feedforward else 0.0)
    assert got["numpy"][3][0] > 3.0  # the near-pi candidate took the other branch
    assert got["numpy"][7].any() and not got["numpy"][7].all()  # some saturated, some not: both branches
    for other in ("torch", "batch_last"):
        for name, w, g in zip(NAMES, got["numpy"], got[other]):
            np.testing.assert_allclose(
                np.asarray(g, float), np.asarray(w, float), rtol=1e-11, atol=1e-12, err_msg=f"{other}: {name}"
            )


class _TorchOnly:
    """A plugin-style cost written for torch alone (no ``arrays``: what the base class assumes)."""

    needs_hessian = needs_full_hessian = False

    def value_grad(self, q, J, H, K, logdet):
        return torch.exp(-q.sum(-1)), -torch.exp(-q.sum(-1))[:, None].expand_as(q)


class _NumpyOnly(_TorchOnly):
    arrays = ("numpy",)

    def value_grad(self, q, J, H, K, logdet):
        return np.exp(-q.sum(-1)), -np.exp(-q.sum(-1))[:, None] * np.ones_like(q)


def test_the_backend_follows_the_batch_size_and_the_cost_arrays(robot):
    P, Pc = PMPParams(), PMPParams(compile=True)
    m = make_cost({"name": "manipulability"}, robot)
    assert [choose_backend(m, P, B, False) for B in (1, 100, 384, 385)] == ["numpy"] * 3 + ["torch"]
    assert choose_backend(m, Pc, 100, True) == "compiled" and choose_backend(m, Pc, 100, False) == "numpy"
    assert choose_backend(_TorchOnly(), P, 10, False) == "torch"  # never through a conversion to NumPy
    assert choose_backend(_NumpyOnly(), P, 5000, False) == "numpy"  # nor to torch
    assert choose_backend(_NumpyOnly(), Pc, 10, True) == "numpy"


def test_a_single_family_cost_runs_on_its_own_backend(robot):
    """A cost with one implementation runs on the backend of its family (no conversion per step):
    the same solve whichever family the cost is written in."""
    from lfd.kinematics.pmp import PMPSolver
    from lfd.placement.problem import base_matrix
    from lfd.testing.placement import synthetic_reference

    ref = synthetic_reference(duration=1.0)
    T = base_matrix(np.array([[-0.45, -0.2, 0.4], [0.33, -0.56, 2.04]]), -0.05)
    s = PMPSolver(PMPParams(converge_s=0.5))
    a, b = s.solve(robot, _TorchOnly(), T, ref), s.solve(robot, _NumpyOnly(), T, ref)
    assert {k[2] for k in s._backends} == {"numpy", "torch"}  # each ran on its own family's backend
    np.testing.assert_allclose(a.q, b.q, rtol=0, atol=1e-10)
    np.testing.assert_allclose(a.cost, b.cost, rtol=1e-10)
