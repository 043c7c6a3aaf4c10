"""Base optimisers (registry kind ``base_optimiser``).

``grid`` (the paper): an nx x ny grid of base positions over x_range x y_range around {R} (default
10 x 10 over [-1, 1] m), yaw facing the task (``yaw: face``: base x axis towards the reference path's
centroid) or a fixed value, optionally several yaw offsets per position; all candidates are
solved in one batch. Then an optional continuous refinement of (x, y, yaw) from the best grid
point: ``refine: cmaes`` (CMA-ES, the ``cmaes`` library, started at the best grid point, one
batch per generation; by default a single generation of 48, since the solver's cost per batch
hardly depends on its size) or ``none`` (the paper). ``score`` is the measure averaged over the task
(``sqrt_det``, or the paper's ``det``). The feasibility thresholds and the keep-out radius are this section's too.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal

import numpy as np
from pydantic import Field, model_validator

from lfd.registry import Params, register


class PlacementCriteria(Params):
    """What makes a base feasible and how it scores: every base optimiser's parameters extend this (the
    placement stage, ``lfd.place`` and the replay's re-solves judge a base by it)."""

    keep_out_radius: float = Field(
        0.20,
        ge=0,
        description="min horizontal distance of the base centre from the fixed part, the held part's start "
        "and the reference path, m (base radius 0.05 + the arm's shoulder + the carried part)",
    )
    err_pos_max_mm: float = Field(1.0, gt=0, description="feasible: tracking error after the transient <= this, mm")
    err_rot_max_deg: float = Field(0.5, gt=0, description="feasible: rotation error after the transient <= this, deg")
    figures: bool = Field(True, description="write the placement figures (heatmap, q(t), manipulability, tracking)")
    score: Literal["sqrt_det", "det"] = Field(
        "sqrt_det",
        description="the score averaged over the task: sqrt_det = sqrt(det(J J^T)) (Yoshikawa's "
        "manipulability), det = det(J J^T) (the paper's)",
    )

    @property
    def err_pos_max(self) -> float:
        """The tracking-error bound in m."""
        return self.err_pos_max_mm * 1e-3

    @property
    def err_rot_max(self) -> float:
        """The rotation-error bound in rad."""
        return float(np.radians(self.err_rot_max_deg))

    @property
    def rounds(self) -> int | None:
        """Batches of candidates one ``optimise`` evaluates, for its progress bar (None: not known ahead)."""
        return None


CRITERIA = PlacementCriteria()  # the defaults, for lfd.place's signature


class GridParams(PlacementCriteria):
    nx: int = Field(10, ge=1, le=200)
    ny: int = Field(10, ge=1, le=200)
    x_range: tuple[float, float] = Field((-1.0, 1.0), description="base x in {R}, m")
    y_range: tuple[float, float] = Field((-1.0, 1.0), description="base y in {R}, m")
    yaw: Literal["face"] | float = Field("face", description="'face' (towards the task) or a fixed yaw in {R}, rad")
    yaw_offsets: list[float] = Field(
        [0.0], min_length=1, max_length=64, description="yaws tried per position, added to yaw, rad"
    )
    refine: Literal["none", "cmaes"] = Field("cmaes", description="continuous refinement from the best grid point")
    refine_rounds: int = Field(
        1,
        ge=1,
        le=100,
        description="CMA-ES generations (one batch each; a batch costs "
        "about as much wall time at 16 candidates as at 100, so few large ones)",
    )
    refine_popsize: int = Field(48, ge=4, le=512, description="CMA-ES candidates per generation")
    refine_sigma_xy: float = Field(0.1, gt=0, description="initial CMA-ES step in x, y, m")
    refine_sigma_yaw: float = Field(0.3, gt=0, description="initial CMA-ES step in yaw, rad")

    @property
    def rounds(self) -> int:
        """The grid, then one batch per CMA-ES generation."""
        return 1 + (self.refine_rounds if self.refine != "none" else 0)

    @model_validator(mode="after")
    def _ranges(self):
        for name in ("x_range", "y_range"):
            lo, hi = getattr(self, name)
            if not lo < hi:
                raise ValueError(f"{name}=({lo}, {hi}): expected lower < upper")
        return self


@dataclass
class OptimiseResult:
    grid: object  # Evaluation of the grid
    grid_shape: tuple[int, int, int]  # (n_yaw, ny, nx)
    rounds: list = field(default_factory=list)  # Evaluations of the refinement generations
    best: np.ndarray | None = None  # (3,) or None when nothing is feasible
    best_score: float = float("nan")
    best_from: str = "none"  # "grid" or "refine"
    sweep_s: float = 0.0
    refine_s: float = 0.0


def _wrap(a):
    return (np.asarray(a) + np.pi) % (2 * np.pi) - np.pi


@register("base_optimiser", "grid", params=GridParams)
class GridOptimiser:
    def __init__(self, params: GridParams):
        self.params = params

    def grid_bases(self, centre_xy: np.ndarray) -> tuple[np.ndarray, tuple[int, int, int]]:
        P = self.params
        xs = np.linspace(*P.x_range, P.nx) if P.nx > 1 else np.array([np.mean(P.x_range)])
        ys = np.linspace(*P.y_range, P.ny) if P.ny > 1 else np.array([np.mean(P.y_range)])
        out = []
        for off in P.yaw_offsets:
            Y, X = np.meshgrid(ys, xs, indexing="ij")  # (ny, nx)
            if P.yaw == "face":
                yaw = np.arctan2(centre_xy[1] - Y, centre_xy[0] - X) + off
            else:
                yaw = np.full_like(X, float(P.yaw) + off)
            out.append(np.stack([X, Y, _wrap(yaw)], -1).reshape(-1, 3))
        return np.concatenate(out), (len(P.yaw_offsets), len(ys), len(xs))

    def optimise(self, problem, rng: np.random.Generator, log=lambda s: None) -> OptimiseResult:
        import time

        P = self.params
        centre = problem.reference.p[:, :2].mean(0)
        bases, shape = self.grid_bases(centre)
        t0 = time.perf_counter()
        grid = problem.evaluate(bases)
        res = OptimiseResult(grid=grid, grid_shape=shape, sweep_s=time.perf_counter() - t0)
        log(f"grid: {grid.feasible.sum()}/{len(bases)} feasible in {res.sweep_s:.2f} s")
        if grid.feasible.any():
            i = int(np.nanargmax(grid.score))
            res.best, res.best_score, res.best_from = bases[i].copy(), float(grid.score[i]), "grid"
        if P.refine == "cmaes" and res.best is not None:
            t1 = time.perf_counter()
            lo = np.array([P.x_range[0], P.y_range[0]])
            hi = np.array([P.x_range[1], P.y_range[1]])
            scale = np.array([P.refine_sigma_xy, P.refine_sigma_xy, P.refine_sigma_yaw])
            es = _cma(res.best, scale, lo, hi, P.refine_popsize, rng)
            for g in range(P.refine_rounds):
                Z = np.stack([es.ask() for _ in range(P.refine_popsize)])  # scaled coordinates, x, y in range
                X = Z * scale
                X[:, 2] = _wrap(X[:, 2])  # the score is periodic in yaw: CMA's own yaw stays unwrapped
                ev = problem.evaluate(X)
                res.rounds.append(ev)
                # minimise: -score where feasible; infeasible ranked after, by their tracking error
                f = np.where(ev.feasible, -np.nan_to_num(ev.score, nan=0.0), 1.0 + ev.err_pos_max)
                es.tell(list(zip(Z, f.tolist(), strict=True)))
                if ev.feasible.any():
                    j = int(np.nanargmax(ev.score))
                    if ev.score[j] > res.best_score:
                        res.best, res.best_score, res.best_from = X[j].copy(), float(ev.score[j]), "refine"
                log(f"cmaes round {g + 1}: best {res.best_score:.5f}")
            res.refine_s = time.perf_counter() - t1
        return res


def _cma(x0, scale, lo, hi, popsize, rng):
    """The ``cmaes`` library's CMA-ES (Hansen's defaults) from x0 in coordinates scaled by ``scale`` (unit
    initial step), x and y bounded by [lo, hi] (the grid's ranges); yaw unbounded. Seeded from ``rng``."""
    from cmaes import CMA

    wide = 1e6  # yaw has no bound; the library wants finite ones
    bounds = np.array([[lo[0], hi[0]], [lo[1], hi[1]], [-wide, wide]]) / scale[:, None]
    return CMA(
        mean=np.asarray(x0, float) / scale,
        sigma=1.0,
        bounds=bounds,
        population_size=popsize,
        seed=int(rng.integers(2**31 - 1)),
    )
