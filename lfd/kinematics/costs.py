"""Redundancy-resolution costs h(q) (registry kind ``cost``), minimised by the PMP solver.

Every cost gives its value and analytic gradient for a batch, from pieces the solver computes once
per step: q (B, n), J (B, 6, n) in {S}, H (B, 6, n, n) = dJ/dq (only when ``needs_hessian``; a lazy
stand-in whose ``contract(K)`` gives <K, dJ_j>_F unless the cost sets ``needs_full_hessian = True``),
K = (J J^T)^-1 J (B, 6, n) and log det(J J^T) (B,).

One ``value_grad`` serves every solver backend: its arguments are all NumPy arrays or all torch
tensors, and ``arrays`` says which the cost takes. The built-ins are written once for both (through
:func:`array_module`); a cost that sets ``arrays = ("torch",)`` (the default, what a plugin written
for torch gets) runs on the torch backends only, ``("numpy",)`` on the NumPy one only: the solver
picks its backend from what the cost takes and never converts arrays per step.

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

import numpy as np
from pydantic import Field, field_validator

from lfd.errors import ConfigError
from lfd.registry import Params, build, entries, register, validate_section


def array_module(x):
    """numpy or torch, whichever ``x`` belongs to (the costs' one implementation for both)."""
    if type(x).__module__.startswith("torch"):
        import torch

        return torch
    return np


class Cost:
    needs_hessian = False
    needs_full_hessian = False
    arrays: tuple[str, ...] = ("torch",)  # the array families value_grad takes: "numpy", "torch"

    def __init__(self, params: Params | None = None):
        self.params = params

    def bind(self, robot) -> Cost:
        """Give the cost the robot's constants (limits); returns self."""
        return self

    def value_grad(self, q, J, H, K, logdet):
        """(h (B,), dh/dq (B, n)) on arrays of one of the families in ``arrays``."""
        raise NotImplementedError


def _kh_contract(K, H):
    """<K, dJ_j>_F for every j: (B, n). ``H`` is the Hessian tensor or a lazy one with ``contract``."""
    if hasattr(H, "contract"):
        return H.contract(K)
    return (K[..., None] * H).sum((1, 2))


class ManipulabilityParams(Params):
    weight: float = Field(5000.0, ge=0, description="h = -weight det(J J^T); det is about 1e-3..1e-2 on the Gen3")


@register("cost", "manipulability", params=ManipulabilityParams)
class Manipulability(Cost):
    needs_hessian = True
    arrays = ("numpy", "torch")

    def value_grad(self, q, J, H, K, logdet):
        wdet = self.params.weight * array_module(logdet).exp(logdet)
        return -wdet, (-2.0 * wdet)[:, None] * _kh_contract(K, H)


class LogManipulabilityParams(Params):
    weight: float = Field(20.0, ge=0, description="h = -weight log det(J J^T)")


@register("cost", "log_manipulability", params=LogManipulabilityParams)
class LogManipulability(Cost):
    needs_hessian = True
    arrays = ("numpy", "torch")

    def value_grad(self, q, J, H, K, logdet):
        w = self.params.weight
        return -w * logdet, (-2.0 * w) * _kh_contract(K, H)


class JointLimitsParams(Params):
    weight: float = Field(1.0, ge=0, description="h = weight/(2n) sum ((q - mid)/(hi - lo))^2")


@register("cost", "joint_limits", params=JointLimitsParams)
class JointLimits(Cost):
    arrays = ("numpy", "torch")

    def bind(self, robot):
        lo, hi = np.asarray(robot.q_lower, float), np.asarray(robot.q_upper, float)
        self._mid, self._range2 = (lo + hi) / 2, (hi - lo) ** 2
        self._as = {}  # the constants in each array family, converted once
        self.n = lo.shape[0]
        return self

    def _constants(self, q):
        xp = array_module(q)
        if xp not in self._as:
            self._as[xp] = (
                (self._mid, self._range2) if xp is np else (xp.as_tensor(self._mid), xp.as_tensor(self._range2))
            )
        return self._as[xp]

    def value_grad(self, q, J, H, K, logdet):
        w = self.params.weight
        mid, range2 = self._constants(q)
        d = q - mid
        h = (d * d / range2).sum(-1) * (w / (2 * self.n))
        return h, d * (w / self.n) / range2


@register("cost", "none")
class NoCost(Cost):
    arrays = ("numpy", "torch")

    def value_grad(self, q, J, H, K, logdet):
        xp = array_module(q)
        return xp.zeros_like(q[:, 0]), xp.zeros_like(q)


class SumParams(Params):
    terms: list[dict[str, Any]] = Field(
        ..., min_length=1, description="cost sections ({name: <cost>, weight: ..., ...}); h = sum of theirs"
    )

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
        self.arrays = tuple(a for a in ("numpy", "torch") if all(a in c.arrays for c in self.terms))

    def bind(self, robot):
        for c in self.terms:
            c.bind(robot)
        return self

    def value_grad(self, q, J, H, K, logdet):
        return _total(c.value_grad(q, J, H, K, logdet) for c in self.terms)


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
