"""What a task is (kind ``task``): the parts, {R}, the held part's start, the grasp, the success test.

A task is a registered kind like the others (``task=box_in_box``, the default; ``task=peg_in_hole``;
``task=file`` for a lab's own MJCF). Its parameter model is the task itself: :class:`TaskBase` holds
what every task shares (the table, where {R} stands, the gripper, the success test) and the generic
vocabulary the rest of lfd reads (``part_start``, ``part_width``, ``depth`` ...); each built-in's
module (``lfd.world.tasks``) holds its own geometry and builds its parts into the scene
(``lfd.world.scene.build_scene``). How to add one: docs/tasks.md.

Frames: {W} mocap world (z up, floor), {R} the fixed part's F/T sensor site (origin at the centre of
the hole's floor, z up), {B} the held part (centre of its bottom face, z up), {G} gripper tool frame
(grasp centre between the fingertips, z = approach direction, x = finger-opening direction).
Lengths in m, angles in rad, masses in kg, forces in N.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import ClassVar, Literal

import numpy as np
from pydantic import Field, field_validator

from lfd.registry import Params, register, validate_section


class GripperGeometry(Params):
    """The parallel-jaw gripper (hand-held for demos; the robot's own gripper has the same geometry)."""

    open_width: float = Field(0.085, gt=0, description="gap between the finger pads when fully open, m")
    pad_thickness: float = Field(0.005, gt=0, description="finger pad thickness along x, m")
    pad_width: float = Field(0.022, gt=0, description="finger pad width along y, m")
    pad_height: float = Field(0.016, gt=0, description="finger pad height along z, centred on {G}, m")
    palm_gap: float = Field(0.022, gt=0, description="palm underside above the grasp centre, m")
    palm_mass: float = Field(0.25, gt=0, description="palm + handle mass, kg")
    finger_mass: float = Field(0.02, gt=0, description="kg per finger")
    grip_force: float = Field(
        24.0, gt=0, description="closing force of the coupled fingers (N); each pad squeezes with half"
    )
    finger_kp: float = Field(2000.0, gt=0, description="finger position servo stiffness, N/m")
    friction: float = Field(1.0, gt=0, description="pad friction coefficient (rubber)")


class SuccessCriteria(Params):
    """The tolerances the task's success predicate applies to the held part's final pose in {R}."""

    pos_tol_mm: float = Field(2.0, gt=0, description="|x|, |y| of {B} in {R}")
    height_tol_mm: float = Field(2.0, gt=0, description="|z| of {B} in {R} (the depth error)")
    tilt_tol_deg: float = Field(3.0, gt=0, description="angle between z_B and z_R")
    require_released: bool = Field(True, description="no gripper-part contact at the end")


class ReleaseRule(Params):
    """When the robot's fingers open at the end of the carry (the replay; the synthetic person lets go by feel)."""

    mode: Literal["planned", "felt"] = Field(
        "planned",
        description="planned: where the reference opens them; felt: the reference's clock is held where they "
        "would start to open, the tool going on down, until the F/T sensor at {R} (as the robot reads it: "
        "tared, filtered, late) feels the held part press on the fixed part, at most wait_s",
    )
    press_N: float = Field(
        1.0, gt=0, le=50, description="felt: F_z on {R} pressing down harder than this, mean of one policy period, N"
    )
    wait_s: float = Field(
        0.5, gt=0, le=5, description="felt: the longest hold; then the fingers open as planned (not felt), s"
    )
    descent_mm_s: float = Field(
        5.0, ge=0, le=20, description="felt: the tool goes on down this fast while it waits (0: it holds still), mm/s"
    )


# Success predicates: name -> f(p_RB (..., 3), R_RB (..., 3, 3), wrench (..., 6) or None, crit) -> (...,) bool,
# the pose (and wrench) part of the test; "released" is added by TaskBase.check_success.
SUCCESS: dict[str, Callable] = {}


def success_predicate(name: str):
    """Register a success predicate under ``name`` (``task.success=NAME``)."""

    def deco(fn):
        SUCCESS[name] = fn
        return fn

    return deco


def _tilt_deg(R_RB: np.ndarray) -> np.ndarray:
    return np.degrees(np.arccos(np.clip(R_RB[..., 2, 2], -1.0, 1.0)))


@success_predicate("seated")
def seated(p_RB, R_RB, wrench, crit: SuccessCriteria) -> np.ndarray:
    """Bottom-face centre within the position and height tolerances of {R}'s origin, tilt within its tolerance."""
    ok_xy = np.maximum(np.abs(p_RB[..., 0]), np.abs(p_RB[..., 1])) * 1e3 <= crit.pos_tol_mm
    ok_z = np.abs(p_RB[..., 2]) * 1e3 <= crit.height_tol_mm
    return ok_xy & ok_z & (_tilt_deg(R_RB) <= crit.tilt_tol_deg)


@success_predicate("depth")
def depth(p_RB, R_RB, wrench, crit: SuccessCriteria) -> np.ndarray:
    """Inserted to depth within the height tolerance and upright within the tilt tolerance (the hole
    itself bounds x, y: a peg at depth is centred to its clearance)."""
    return (np.abs(p_RB[..., 2]) * 1e3 <= crit.height_tol_mm) & (_tilt_deg(R_RB) <= crit.tilt_tol_deg)


class TaskBase(Params):
    """What every task shares; a task's own model adds its parts and defines the generic properties."""

    table_height: float = Field(0.75, gt=0, description="table top above the floor, m")
    p_W_R: tuple[float, float, float] = Field((0.0, 0.0, 0.80), description="{R} origin in {W}, m")
    yaw_W_R: float = Field(0.0, description="yaw of {R} about the vertical, rad")
    success: str = Field(
        "seated", description="the registered success predicate (lfd.world.task.SUCCESS: seated, depth)"
    )
    tolerance: SuccessCriteria = SuccessCriteria()
    release: ReleaseRule = ReleaseRule()
    gripper: GripperGeometry = GripperGeometry()
    # the demonstrated spread of the parts: how the demonstrations' starts vary (the synthetic world
    # draws them so; distribution=demonstrated replays it, and the situations say what lies within it)
    held_sigma: tuple[float, float] = Field(
        (0.015, 5.0),
        description="[m, deg]: 1 sigma of where the held part is put down for a demonstration, normal around "
        "part_start in x and y and in yaw",
    )
    held_spread: tuple[float, float] = Field(
        (0.0, 0.0),
        description="[m, deg]: the held part's start also drawn per demonstration uniformly within +-m in x "
        "and y and +-deg in yaw around part_start (the task frame {B0} varies; 0: off, e.g. [0.05, 30])",
    )
    fixed_spread: tuple[float, float] = Field(
        (0.0, 0.0),
        description="[m, deg]: the fixed part's pose drawn per demonstration uniformly within +-m in x and y "
        "and +-deg in yaw about {R}'s origin, around p_W_R / yaw_W_R ({R} varies in {W}; 0: off, e.g. [0.1, 45])",
    )

    def __init__(self, params: TaskBase | None = None, /, **data):
        """``Model(**fields)``, or ``Model(validated_section)`` as the registry builds an implementation."""
        if params is not None:
            data = {**params.model_dump(exclude={"name"}), **data}
        super().__init__(**data)

    @field_validator("held_sigma", "held_spread", "fixed_spread")
    @classmethod
    def _spread(cls, v: tuple[float, float], info) -> tuple[float, float]:
        m, deg = v
        top_m, top_deg = (0.1, 30) if info.field_name == "held_sigma" else (0.3, 180)
        if not (0 <= m <= top_m and 0 <= deg <= top_deg):
            raise ValueError(f"{info.field_name}={[m, deg]}: expected [0 <= m <= {top_m}, 0 <= deg <= {top_deg}]")
        return v

    @field_validator("success")
    @classmethod
    def _known_predicate(cls, v: str) -> str:
        if v not in SUCCESS:
            raise ValueError(f"unknown success predicate {v!r}; registered: {', '.join(sorted(SUCCESS))}")
        return v

    # the generic vocabulary (each task defines these) ----------------------------------------------
    # part_start (x, y, yaw) in {R}; part_width (finger width on the part), part_height, part_mass,
    # grasp_height (grasp centre above {B}), clearance (radial / per side), depth (hole floor to rim),
    # hole_half (hole half-width / radius), outer_half (fixed part's outer half-width), friction,
    # below_R (the fixed part's extent below {R}), yaw_period (the part looks the same every this, rad),
    # twist_ok (a twist about the vertical means something), phases (the analysis windows), held_name and
    # fixed_name (what figures and reports call the parts).
    yaw_period: ClassVar[float] = float(2 * np.pi)
    twist_ok: ClassVar[bool] = True
    # what figures and reports call the parts (a task says its own: "box", "receptacle")
    held_name: ClassVar[str] = "held part"
    fixed_name: ClassVar[str] = "fixed part"
    # analysis windows as (first, last) phase of the demonstrations: the landing, and the hold while seated
    phases: ClassVar[dict[str, tuple[str, str]]] = {"landing": ("insert", "settle"), "seated_hold": ("settle", "open")}

    def add_fixed_part(self, body) -> None:
        """Geoms and inertia of the fixed part on its static body at {R} (the scene adds the site and F/T sensor)."""
        raise NotImplementedError

    def add_held_part(self, body) -> None:
        """Geoms (the first named ``box_geom``) and inertia of the held part on its free body at {B}."""
        raise NotImplementedError

    def physics(self, spec) -> None:
        """Task-specific solver options (default: none)."""

    def seated_poses(self, p_RB, R_RB, wrench=None) -> np.ndarray:
        """The pose (and wrench) part of the success test on part poses in {R} -> (...,) bool."""
        return SUCCESS[self.success](np.asarray(p_RB, float), np.asarray(R_RB, float), wrench, self.tolerance)

    def check_success(self, p_RB, R_RB, touching: bool, wrench=None) -> dict:
        """The success test on the final part pose in {R} (the predicate, then "released" if required)."""
        p_RB, R_RB = np.asarray(p_RB, float), np.asarray(R_RB, float)
        released = not touching
        ok = bool(self.seated_poses(p_RB, R_RB, wrench)) and (released or not self.tolerance.require_released)
        return {
            "success": ok,
            "xy_mm": [float(p_RB[0] * 1e3), float(p_RB[1] * 1e3)],
            "z_mm": float(p_RB[2] * 1e3),
            "tilt_deg": float(_tilt_deg(R_RB)),
            "released": bool(released),
        }

    @property
    def rest_z_R(self) -> float:
        """z of {B} in {R} when the held part stands on the table."""
        return self.table_height - self.p_W_R[2]


def register_task(name: str, model: type[TaskBase]) -> type[TaskBase]:
    """Register a task model under ``name``: the model is the implementation, and the validated
    section is the task itself (``cfg.task``)."""
    register("task", name, params=model)(model)  # its validated sections pickle (lfd.registry._reduce_params)
    return model


def task_config(raw: dict | TaskBase | None = None, where: str = "task") -> TaskBase:
    """A validated task section from a raw dict (no ``name``: the default task, as in runs made before
    tasks were a kind), a validated one, or None (the defaults)."""
    if isinstance(raw, TaskBase):
        return raw
    from lfd.world.tasks import box_in_box, file_task, peg_in_hole  # noqa: F401  (the built-in tasks register)

    raw = dict(raw or {})
    raw.setdefault("name", "box_in_box")
    return validate_section("task", raw, path=where)


def __getattr__(name: str):
    if name == "TaskConfig":  # the default task's model (the name before tasks were a kind)
        from lfd.world.tasks.box_in_box import BoxInBox

        return BoxInBox
    raise AttributeError(name)
