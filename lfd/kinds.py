"""The interface of each registry kind (``lfd.registry`` keeps the implementations): one Protocol per
kind naming the methods the pipeline calls on an implementation, the table ``INTERFACES`` of them,
the kinds ``KINDS`` and the methods a kind requires (what registration checks a plugin for).
"""

from __future__ import annotations

from typing import Any, Protocol


# The interface of each kind: what the stages call. Attributes read besides these (``params``,
# ``needs_tool``, ...) are documented in docs/plugins.md; base classes in the modules named there
# provide them.
class Demos(Protocol):
    """A source of demonstrations (kind ``demos``): synthetic, C3D, CSV, npz ..."""

    def __call__(self, ctx) -> Any:
        """The demos stage: a ``StageResult`` whose artefact ``recordings`` is a list of ``MarkerRecording``."""
        ...


class Filter(Protocol):
    """Marker trajectories to gripper poses (kind ``filter``; base class ``lfd.mocap.filters.PoseFilter``)."""

    def process(self, rec, markers) -> tuple[Any, dict]:
        """One trial's ``MarkerRecording`` and the marker layout -> (``PoseTrajectory`` in {R}, report dict)."""
        ...


class Regressor(Protocol):
    """Demonstrations to a reference (kind ``regressor``; base class ``lfd.stats.regressors.DemoRegressor``)."""

    def fit(self, demos, seed: int = 0) -> Any:
        """Fit on the dataset ``demos`` (``lfd.stats.dataset.Demos``: [p, r, d] over time); returns self."""
        ...

    def predict(self, t) -> tuple[Any, Any]:
        """(mean (T, 7), cov (T, 7, 7)) of [p, r, d] at the times t (T,) s, r in the dataset's chart."""
        ...

    def model_arrays(self) -> dict:
        """The fitted model as named arrays (the stage's ``gmm`` artefact)."""
        ...


class Cost(Protocol):
    """The redundancy cost h(q) the PMP solver descends (kind ``cost``; base class ``lfd.kinematics.costs.Cost``)."""

    def bind(self, robot) -> Any:
        """The cost for this robot model (its joint limits ...); returns the bound cost."""
        ...

    def value_grad(self, q, J, H, K, logdet) -> tuple[Any, Any]:
        """(h (B,), dh/dq (B, 7)) at joint angles q (B, 7) rad, with the Jacobian J, the Hessian H (when the
        cost ``needs_hessian``), K = J J^T and log det K of each candidate."""
        ...


class Solver(Protocol):
    """Joint trajectories that track a reference from candidate bases (kind ``solver``)."""

    def solve(self, robot, cost, T_R_S, reference, k_h_scale=None) -> Any:
        """The solution for every base T_R_S (B, 4, 4) in {R} at once: q (B, T, 7) rad, errors, manipulability."""
        ...


class BaseOptimiser(Protocol):
    """Where the robot stands (kind ``base_optimiser``; its parameters extend
    ``lfd.placement.optimisers.PlacementCriteria``)."""

    def optimise(self, problem, rng, log=None) -> Any:
        """Candidate bases scored by ``problem.evaluate`` (a ``PlacementProblem``) -> ``OptimiseResult``."""
        ...


class CalibrationMethod(Protocol):
    """Joint offsets and the base pose estimated from measurements (kind ``calibration``)."""

    def __call__(self, model, q_task, T_R_S_nominal, truth, rng) -> tuple[Any, dict]:
        """(``Calibration``, info dict) for the robot model, the task's joint path q_task (T, 7) rad, the
        nominal base T_R_S, the simulated robot ``truth`` it measures and a seeded generator."""
        ...


class Controller(Protocol):
    """The replay's torque law at 1 kHz (kind ``controller``)."""

    def reset(self, ref) -> None:
        """Before each trial: the ``ControlReference`` (joint targets, and tool targets when ``needs_tool``)."""
        ...

    def __call__(self, k: int, state) -> Any:
        """Joint torques (7,) N m at control step k for the ``ControlState`` (q, qd, bias, payload)."""
        ...


class Robot(Protocol):
    """A serial arm (kind ``robot``; its parameters extend ``lfd.kinematics.robot.RobotConfig``, its
    implementation is ``lfd.kinematics.robot.RobotModel``)."""

    def fk(self, q) -> Any:
        """Tool poses T_S_E (B, 4, 4) for joint angles q (B, n) rad."""
        ...

    def jacobian(self, q) -> Any:
        """Geometric Jacobians of {E} in {S} (B, 6, n), linear rows first."""
        ...


class Adaptation(Protocol):
    """An online correction of the replay from the sensed wrench (kind ``adaptation``; base class
    ``lfd.control.adaptation.Adaptation``)."""

    def reset(self, ctx) -> None:
        """Before each trial: the ``AdaptContext`` (reference, grasp and release times, task, sensor rate)."""
        ...

    def __call__(self, obs) -> Any:
        """One ``Observation`` (time, F/T samples, tool pose) -> a ``Command`` (tool offset in {R}, clock rate)."""
        ...


class Task(Protocol):
    """What a task is (kind ``task``; base class ``lfd.world.task.TaskBase``): its parts and its success test."""

    def add_fixed_part(self, body) -> None:
        """Geoms and inertia of the fixed part on its static MjSpec body at {R}."""
        ...

    def add_held_part(self, body) -> None:
        """Geoms and inertia of the held part on its free MjSpec body at {B}."""
        ...

    def check_success(self, p_RB, R_RB, touching: bool, wrench=None) -> dict:
        """The success test on the held part's final pose in {R} (and the wrench): a dict with ``success``."""
        ...


INTERFACES: dict[str, type] = {
    "demos": Demos,
    "filter": Filter,
    "regressor": Regressor,
    "cost": Cost,
    "solver": Solver,
    "base_optimiser": BaseOptimiser,
    "calibration": CalibrationMethod,
    "controller": Controller,
    "adaptation": Adaptation,
    "task": Task,
    "robot": Robot,
}
KINDS = tuple(INTERFACES)

# The parameter model a kind's implementation must extend where its stage reads fields of it
# ("module:Class", imported when such an implementation registers); any other kind: lfd.registry.Params.
PARAMS_BASES: dict[str, tuple[str, str]] = {
    "regressor": ("lfd.stats.regressors:CommonParams", "the reference's rate, chart and figures the stage reads"),
    "controller": ("lfd.control.controllers:ControllerParams", "the payload compensation and safety filter limits"),
    "adaptation": ("lfd.control.adaptation:AdaptationParams", "the correction's bounds the runner applies"),
    "base_optimiser": ("lfd.placement.optimisers:PlacementCriteria", "the feasibility bounds and the score"),
}


def required_methods(kind: str) -> list[str]:
    proto = INTERFACES[kind]
    return [n for n, v in vars(proto).items() if callable(v) and (n == "__call__" or not n.startswith("_"))]
