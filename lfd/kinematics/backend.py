"""The one interface every PMP backend implements (lfd.kinematics.backend_numpy, backend_torch).

The solver's loop (lfd.kinematics.pmp_run) only calls these; which backend runs a batch is chosen
once, from its size, ``solver.compile`` and the arrays the cost takes (lfd.kinematics.pmp.choose_backend).
``q`` below is the backend's own state array (NumPy or torch, candidates first or last); targets
come from the backend in the same layout.
"""

from __future__ import annotations

from typing import Any, Protocol

import numpy as np

from lfd.kinematics.pmp_inputs import SolveInputs


class Backend(Protocol):
    name: str  # "numpy", "torch", "compiled"
    batch_last: bool  # q is (n, B) when true, (B, n) otherwise
    in_place: bool  # step writes its results into ``out`` (the recorder's rows) when given

    def state(self, q: np.ndarray) -> Any:
        """(B, n) NumPy -> the backend's q."""

    def numpy_q(self, q) -> np.ndarray:
        """The backend's q -> (B, n) NumPy."""

    def numpy_rows(self, x) -> np.ndarray:
        """A per-candidate result of :meth:`step` as NumPy, in the backend's layout."""

    def gains(self, k_h: np.ndarray) -> Any:
        """-k_h A per candidate and joint, the law's cost-term factor."""

    def first_target(self, inp: SolveInputs) -> tuple:
        """(pG, RG, v = 0): the first reference pose in every {S}, the convergence phase's target."""

    def targets(self, inp: SolveInputs):
        """Indexable by substep m: (pG, RG, v) in every {S}."""

    def hold_error(self, q, target, nkA) -> np.ndarray:
        """|p_G - p_E| (B,) NumPy at q to ``target``."""

    def step(self, q, pG, RG, v, dt: float, nkA, ff: float, out=None) -> tuple:
        """One step of the law: (q_next, qd, err_pos, err_rot, manipulability, cost, limit_hit, saturated)."""

    def evaluate(self, q: np.ndarray, pG: np.ndarray, RG: np.ndarray) -> tuple:
        """err_pos, err_rot, manipulability, cost (N,) NumPy of postures q (N, n) to targets in {S}."""

    def fk(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """R_E (B, 3, 3), p_E (B, 3) NumPy in {S}."""


class Ops(Protocol):
    """The array operations the law (lfd.kinematics.pmp_law) reads the backend's arrays through:
    products with J (6, n) and K = (J J^T)^-1 J per candidate, reductions over the joints, and
    elementwise ones. ``out``: where the NumPy backend writes a result (others ignore it)."""

    def row(self, i: int) -> Any: ...
    def floor_dt(self, dt) -> Any: ...
    def scale(self, x, s, out) -> Any: ...
    def add_scaled(self, w, v, s, out) -> Any: ...
    def J_mul(self, J, x, out) -> Any: ...  # J x: joint -> task space
    def K_mul(self, K, rows: list) -> list: ...  # K^T w for each task-space w
    def Jt_mul(self, J, x) -> Any: ...  # J^T x
    def joint_max(self, x) -> Any: ...
    def joint_min(self, x) -> Any: ...
    def joint_any(self, x, out) -> Any: ...
    def greater(self, x, t, out) -> Any: ...
    def divide(self, x, y, out) -> Any: ...
    def clamp(self, x, lo, hi, out) -> Any: ...
    def flat(self, x) -> Any: ...
