"""PMP (passive motion paradigm) redundancy resolution, batched over candidate bases (kind ``solver``).

``PMPSolver.solve`` tracks a reference T_R_G(t) from every candidate base T_R_S: the law
(lfd.kinematics.pmp_law, written once) runs on one backend, chosen once per batch from its size,
``compile`` and the array families the cost takes (:func:`choose_backend`):

- ``numpy`` (lfd.kinematics.backend_numpy): NumPy, candidates on the last axis; the default up to
  ``NUMPY_MAX_B`` candidates, where an eager step costs mostly the fixed price of each array call;
- ``torch`` (lfd.kinematics.backend_torch.TorchEager): eager torch, candidates first, above that;
- ``compiled`` (TorchCompiled): the batch-last torch step under torch.compile (``compile: true``;
  without a C++ compiler, or when inductor fails, one line on stderr and the eager choice).

``solve`` also takes a list of B references on one time grid, candidate b tracking its own from its
base: the same numbers as B separate solves, to float rounding.

Integration (pmp law): explicit Euler with ``substeps`` per reference sample; the target moves within
a sample interval by linear (position) / geodesic (rotation) interpolation. gauss_newton steps once
per sample (more when a sample interval exceeds ``gn_max_dt``); with ``gn_stride`` > 1 only at every
gn_stride-th sample, the postures in between interpolated (a cubic through the 4 nearest steps') and
evaluated in large batches after the loop (lfd.kinematics.pmp_fill).

Initial posture q0: from ``robot.home`` the same law (no feedforward, cost on) converges on the
first reference pose for ``converge_s`` seconds of simulated time at ``converge_dt``
(``gn_converge_dt`` for gauss_newton); a candidate still ``hold_unreachable`` away from it is held.
"""

from __future__ import annotations

import math

import numpy as np

from lfd.errors import ConfigError, InputError
from lfd.kinematics.compile_support import compile_unavailable, first_line, say_once
from lfd.kinematics.pmp_inputs import SolveInputs, interp_reference
from lfd.kinematics.pmp_params import PMPParams
from lfd.kinematics.pmp_result import SolveResult
from lfd.registry import register

__all__ = [
    "PMPParams",
    "PMPSolver",
    "SolveResult",
    "SolveInputs",
    "choose_backend",
    "compile_unavailable",
    "NUMPY_MAX_B",
]

# the NumPy backend up to this many candidates, eager torch above (BENCHMARKS.md, "scaling": where
# NumPy's per-call price stops dominating the step)
NUMPY_MAX_B = 384


def choose_backend(cost, params: PMPParams, B: int, compiled_ok: bool) -> str:
    """``numpy``, ``torch`` or ``compiled`` for B candidates: the compiled step when asked for and
    available, else NumPy up to NUMPY_MAX_B, eager torch above; only backends whose arrays the cost
    takes (``cost.arrays``: a cost runs on its own family, never through a conversion per step)."""
    arrays = tuple(getattr(cost, "arrays", ("torch",)))
    if params.compile and compiled_ok and "torch" in arrays:
        return "compiled"
    if "numpy" in arrays and (B <= NUMPY_MAX_B or "torch" not in arrays):
        return "numpy"
    if "torch" in arrays:
        return "torch"
    raise ConfigError(
        f"config error: cost {type(cost).__name__}: arrays={arrays!r}; expected 'numpy' and/or "
        "'torch' (the array family its value_grad takes)"
    )


@register("solver", "pmp", params=PMPParams)
class PMPSolver:
    def __init__(self, params: PMPParams):
        self.params = params
        if not isinstance(params.gains, (int, float)) and (not params.gains or min(params.gains) <= 0):
            raise ConfigError(
                f"config error: solver.gains={params.gains}: expected a number or one number > 0 per joint"
            )
        self._backends: dict = {}
        self._compile_failed = False
        self.backend_name: str | None = None  # force one backend (tests and benchmarks); None = choose_backend

    def with_backend(self, name: str | None) -> PMPSolver:
        """This solver with every batch on the backend ``name`` (``numpy``, ``torch``, ``compiled``)."""
        self.backend_name = name
        return self

    def backend(self, robot, cost, name: str):
        """The backend ``name`` for this robot and cost (built once; the compiled one compiles here)."""
        key = (id(robot), id(cost), name)
        if key not in self._backends:
            if name == "numpy":
                from lfd.kinematics.backend_numpy import NumpyBackend as cls
            elif name == "torch":
                from lfd.kinematics.backend_torch import TorchEager as cls
            else:
                from lfd.kinematics.backend_torch import TorchCompiled as cls
            self._backends[key] = cls(robot, cost, self.params)
        return self._backends[key]

    def _compiled_ok(self, robot, cost) -> bool:
        """Whether the compiled step runs here: one line on stderr (once) and False when it cannot."""
        if not self.params.compile or self._compile_failed or "torch" not in getattr(cost, "arrays", ("torch",)):
            return False
        why = compile_unavailable()
        if why is None:
            b = self.backend(robot, cost, "compiled")
            try:
                b.warm(2)
                return True
            except Exception as e:  # noqa: BLE001  (a missing compiler or any inductor failure)
                why = f"torch.compile failed ({first_line(e)})"
        self._compile_failed = True
        say_once(
            f"lfd: solver.compile: {why}; running the solver step eagerly instead "
            "(same results to float rounding, only slower)"
        )
        return False

    def picker(self, robot, cost):
        """B -> the backend for B candidates (one choice per batch)."""
        if self.backend_name is not None:
            return lambda B: self.backend(robot, cost, self.backend_name)
        ok = self._compiled_ok(robot, cost)
        return lambda B: self.backend(robot, cost, choose_backend(cost, self.params, B, ok))

    def evaluator(self, robot, cost):
        """The eager backend for the evaluations outside the loop (held postures, samples between steps)."""
        return self.backend(robot, cost, "torch" if "torch" in getattr(cost, "arrays", ("torch",)) else "numpy")

    def substeps_for(self, t: np.ndarray) -> int:
        """Substeps per sample: at least ``substeps``, more when a sample interval exceeds ``max_dt``."""
        dt_max = float(np.max(np.diff(t)))
        if self.params.law == "gauss_newton":
            return max(1, int(math.ceil(dt_max / self.params.gn_max_dt - 1e-9)))
        return max(self.params.substeps, int(math.ceil(dt_max / self.params.max_dt - 1e-9)))

    def inputs(
        self, robot, T_R_S: np.ndarray, reference, k_h_scale=None, q_init=None
    ) -> tuple[SolveInputs, np.ndarray]:
        """The solve's inputs at its step samples, checked (one line naming the field), and those samples' indices."""
        P = self.params
        B = T_R_S.shape[0]
        per = isinstance(reference, (list, tuple))
        refs = list(reference) if per else [reference]
        if per and len(refs) != B:
            raise InputError(f"solver: {len(refs)} references for {B} candidate bases; expected one each")
        t = np.asarray(refs[0].t, float)
        if t.ndim != 1 or len(t) < 2 or np.any(np.diff(t) <= 0):
            raise InputError(f"reference.t: expected >= 2 strictly increasing times, got shape {t.shape}")
        for b, ref in enumerate(refs):
            where = f"reference[{b}]" if per else "reference"
            if b and not np.array_equal(np.asarray(ref.t, float), t):
                raise InputError(f"{where}.t: expected the time grid of reference[0] (one grid for the batch)")
            for name, arr, shape in (("p", ref.p, (len(t), 3)), ("R", ref.R, (len(t), 3, 3))):
                if np.shape(arr) != shape or not np.all(np.isfinite(arr)):
                    raise InputError(f"{where}.{name}: expected finite array of shape {shape}, got {np.shape(arr)}")
        kh = P.k_h * (np.ones(B) if k_h_scale is None else np.asarray(k_h_scale, float))
        if kh.shape != (B,):
            raise InputError(f"solver: k_h_scale has shape {np.shape(k_h_scale)}; expected ({B},), one per base")
        idx = self.step_samples(t)
        ts = t[idx]
        n = self.substeps_for(ts)
        interp = [interp_reference(ts, np.asarray(r.p, float)[idx], np.asarray(r.R, float)[idx], n) for r in refs]
        if per:  # (M, B, ...): the substeps' targets of every candidate's own reference
            Pm, Rm, TWm = (np.stack([x[k] for x in interp], 1) for k in range(3))
            DTm = interp[0][3]
        else:
            Pm, Rm, TWm, DTm = interp[0]
        T_S_R = np.linalg.inv(T_R_S)
        q = np.broadcast_to(robot.home if q_init is None else q_init, (B, robot.n)).astype(float)
        inp = SolveInputs(
            t=ts,
            substeps=n,
            P=Pm,
            R=Rm,
            TW=TWm,
            DT=DTm,
            R_SR=T_S_R[:, :3, :3].copy(),
            t_SR=T_S_R[:, :3, 3].copy(),
            k_h=kh,
            q=q,
        )
        return inp, idx

    def solve(
        self,
        robot,
        cost,
        T_R_S: np.ndarray,
        reference,
        k_h_scale: np.ndarray | None = None,
        q_init: np.ndarray | None = None,
    ) -> SolveResult:
        """Track ``reference`` (a lfd.types.Reference in {R}) from every base T_R_S (B, 4, 4).

        ``reference`` may also be a list of B references on one time grid, candidate b tracking its own
        (the same bases and law). ``k_h_scale`` (B,) multiplies k_h per candidate (0 = the same run
        without the cost); ``q_init`` (n,) or (B, n).
        """
        import torch

        from lfd.kinematics.pmp_fill import fill_between
        from lfd.kinematics.pmp_run import run

        T_R_S = np.asarray(T_R_S, float)
        if T_R_S.ndim == 2:
            T_R_S = T_R_S[None]
        inp, idx = self.inputs(robot, T_R_S, reference, k_h_scale, q_init)
        threads_before = torch.get_num_threads()
        if self.params.threads:
            torch.set_num_threads(self.params.threads)
        try:
            ev = self.evaluator(robot, cost)
            res = run(self.picker(robot, cost), ev, inp, self.params)
            t = np.asarray(reference[0].t if isinstance(reference, (list, tuple)) else reference.t, float)
            if len(idx) < len(t):
                res = fill_between(ev, robot.q_lower, robot.q_upper, res, idx, t, reference, np.linalg.inv(T_R_S))
            return res
        finally:
            torch.set_num_threads(threads_before)

    def step_samples(self, t: np.ndarray) -> np.ndarray:
        """Indices of the reference samples the solver steps at: every one, or with ``gn_stride``
        every gn_stride-th (no two more than gn_max_dt apart) and the last."""
        P = self.params
        if P.law != "gauss_newton" or P.gn_stride == 1 or len(t) < 3:
            return np.arange(len(t))
        stride = max(1, min(P.gn_stride, int(math.floor(P.gn_max_dt / float(np.max(np.diff(t))) + 1e-9))))
        idx = np.arange(0, len(t), stride)
        return idx if idx[-1] == len(t) - 1 else np.append(idx, len(t) - 1)
