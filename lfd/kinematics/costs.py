"""Redundancy-resolution costs h(q) (registry kind ``cost``), minimised by the PMP solver.

Every cost gives its value and analytic gradient for a batch, from pieces the solver computes once
per step: q (B, n), J (B, 6, n) in {S}, H (B, 6, n, n) = dJ/dq (only when ``needs_hessian``; on the
eager path a lazy stand-in whose ``contract(K)`` gives <K, dJ_j>_F; a cost that needs H itself sets
``needs_full_hessian = True``),
K = (J J^T)^-1 J (B, 6, n) and log det(J J^T) (B,).

Every cost has a ``weight`` (its scale; the solver's k_h multiplies all of them):
- ``manipulability``: h = -w det(J J^T). Trace identity:
  dh/dq_j = -w det(JJ^T) tr((JJ^T)^-1 (dJ_j J^T + J dJ_j^T)) = -2 w det(JJ^T) <K, dJ_j>_F.
- ``log_manipulability``: h = -w log det(J J^T), dh/dq_j = -2 w <K, dJ_j>_F (scale-free).
- ``joint_limits``: h = w/(2n) sum_i ((q_i - mid_i)/(hi_i - lo_i))^2 (Liegeois), over the robot's limits.
- ``none``: h = 0.
- ``sum``: the sum over ``terms``, each a cost section validated through the registry.

The manipulability measure reported everywhere is w = sqrt(det(J J^T)).
"""
from __future__ import annotations

from typing import Any

from pydantic import Field, field_validator

from lfd.errors import ConfigError
from lfd.registry import Params, build, entries, register, validate_section


class Cost:
    needs_hessian = False
    needs_full_hessian = False
    value_needs_K = True  # :meth:`value` reads K (false: the solver may pass None)

    def __init__(self, params: Params | None = None):
        self.params = params

    def bind(self, robot) -> "Cost":
        """Give the cost the robot's constants (limits); returns self."""
        return self

    def value_grad(self, q, J, H, K, logdet):
        raise NotImplementedError

    def value(self, q, J, H, K, logdet):
        """h(q) alone (the same arguments as :meth:`value_grad`)."""
        return self.value_grad(q, J, H, K, logdet)[0]

    def value_grad_numpy(self, q, J, H, K, logdet):
        """:meth:`value_grad` on NumPy arrays (the NumPy solver step; ``H.contract_numpy(K)`` gives
        <K, dJ_j>_F). This fallback runs the torch one on zero-copy views."""
        import torch

        h, g = self.value_grad(torch.from_numpy(q), torch.from_numpy(J), H, torch.from_numpy(K),
                               torch.from_numpy(logdet))
        return h.numpy(), g.numpy()


def _kh_contract(K, H):
    """<K, dJ_j>_F for every j: (B, n). ``H`` is the Hessian tensor or a lazy one with ``contract``."""
    if hasattr(H, "contract"):
        return H.contract(K)
    return (K.unsqueeze(-1) * H).sum((1, 2))


class ManipulabilityParams(Params):
    weight: float = Field(5000.0, ge=0, description="h = -weight det(J J^T); det is about 1e-3..1e-2 on the Gen3")


@register("cost", "manipulability", params=ManipulabilityParams)
class Manipulability(Cost):
    needs_hessian = True
    value_needs_K = False

    def value_grad(self, q, J, H, K, logdet):
        import torch

        wdet = self.params.weight * torch.exp(logdet)
        return -wdet, (-2.0 * wdet).unsqueeze(-1) * _kh_contract(K, H)

    def value(self, q, J, H, K, logdet):
        import torch

        return -self.params.weight * torch.exp(logdet)

    def value_grad_numpy(self, q, J, H, K, logdet):
        import numpy as np

        wdet = self.params.weight * np.exp(logdet)
        return -wdet, (-2.0 * wdet)[:, None] * H.contract_numpy(K)


class LogManipulabilityParams(Params):
    weight: float = Field(20.0, ge=0, description="h = -weight log det(J J^T)")


@register("cost", "log_manipulability", params=LogManipulabilityParams)
class LogManipulability(Cost):
    needs_hessian = True
    value_needs_K = False

    def value_grad(self, q, J, H, K, logdet):
        w = self.params.weight
        return -w * logdet, (-2.0 * w) * _kh_contract(K, H)

    def value(self, q, J, H, K, logdet):
        return -self.params.weight * logdet

    def value_grad_numpy(self, q, J, H, K, logdet):
        w = self.params.weight
        return -w * logdet, (-2.0 * w) * H.contract_numpy(K)


class JointLimitsParams(Params):
    weight: float = Field(1.0, ge=0, description="h = weight/(2n) sum ((q - mid)/(hi - lo))^2")


@register("cost", "joint_limits", params=JointLimitsParams)
class JointLimits(Cost):
    value_needs_K = False
    def bind(self, robot):
        import torch

        lo = torch.as_tensor(robot.q_lower, dtype=torch.float64)
        hi = torch.as_tensor(robot.q_upper, dtype=torch.float64)
        self.mid = (lo + hi) / 2
        self.range2 = (hi - lo) ** 2
        self.n = lo.shape[0]
        return self

    def value_grad(self, q, J, H, K, logdet):
        w = self.params.weight
        d = q - self.mid
        h = (d * d / self.range2).sum(-1) * (w / (2 * self.n))
        return h, d * (w / self.n) / self.range2

    def value_grad_numpy(self, q, J, H, K, logdet):
        w = self.params.weight
        d = q - self.mid.numpy()
        r2 = self.range2.numpy()
        return (d * d / r2).sum(-1) * (w / (2 * self.n)), d * (w / self.n) / r2


@register("cost", "none")
class NoCost(Cost):
    value_needs_K = False
    def value_grad(self, q, J, H, K, logdet):
        import torch

        return torch.zeros_like(q[:, 0]), torch.zeros_like(q)

    def value_grad_numpy(self, q, J, H, K, logdet):
        import numpy as np

        return np.zeros(q.shape[0]), np.zeros_like(q)


class SumParams(Params):
    terms: list[dict[str, Any]] = Field(
        ..., min_length=1, description="cost sections ({name: <cost>, weight: ..., ...}); h = sum of theirs")

    @field_validator("terms")
    @classmethod
    def _terms_valid(cls, terms):
        out = []
        for i, t in enumerate(terms):
            if not isinstance(t, dict) or "name" not in t:
                raise ValueError(f"terms[{i}] must be a mapping with a 'name' (a cost)")
            if t["name"] == "sum":
                raise ValueError(f"terms[{i}]: nested 'sum' is not supported")
            if t["name"] not in entries("cost"):
                avail = ", ".join(sorted(n for n in entries("cost") if n != "sum"))
                raise ConfigError(f"config error: cost.terms[{i}].name={t['name']!r}: unknown cost; available: {avail}")
            # a ConfigError (not a ValueError) passes through pydantic unchanged: one line naming the term
            out.append(validate_section("cost", t, path=f"cost.terms[{i}]").model_dump())
        return out


@register("cost", "sum", params=SumParams)
class SumCost(Cost):
    def __init__(self, params: SumParams):
        super().__init__(params)
        self.terms = [build("cost", t) for t in params.terms]
        self.needs_hessian = any(c.needs_hessian for c in self.terms)
        self.needs_full_hessian = any(c.needs_full_hessian for c in self.terms)
        self.value_needs_K = any(c.value_needs_K for c in self.terms)

    def bind(self, robot):
        for c in self.terms:
            c.bind(robot)
        return self

    def value_grad(self, q, J, H, K, logdet):
        return _total(c.value_grad(q, J, H, K, logdet) for c in self.terms)

    def value(self, q, J, H, K, logdet):
        return sum(c.value(q, J, H, K, logdet) for c in self.terms)

    def value_grad_numpy(self, q, J, H, K, logdet):
        return _total(c.value_grad_numpy(q, J, H, K, logdet) for c in self.terms)


def make_cost(section, robot) -> Cost:
    """Build a cost from its (validated or raw) section and bind it to the robot."""
    return build("cost", section).bind(robot)


def _total(terms):
    """(sum of h, sum of dh/dq) over the terms' (h, g) pairs, in their order (the same additions as a loop)."""
    h_tot = g_tot = None
    for h, g in terms:
        h_tot = h if h_tot is None else h_tot + h
        g_tot = g if g_tot is None else g_tot + g
    return h_tot, g_tot
