"""Built-in task ``peg_in_hole``: a round peg into a chamfered round hole, vertical, no twist.

A 20 mm peg (50 mm long, standing on the table at the start) goes into a hole with 0.2 mm of radial
clearance, 25 mm deep, whose rim has a 2 mm 45-degree lead-in. MuJoCo has no concave primitive and
collides a mesh as its convex hull, so the hole is a regular polygon of box walls (``facets`` of
them, each inner face tangent to the hole's circle: the clearance is 0.2 mm at a facet's centre and
``r / cos(pi / facets) - r`` more at its corners). The peg is a cylinder; its flat end on the hole's
floor and the table is a face contact, which the general convex collider reports as several points
only with multi-point CCD (on by default since MuJoCo 4: ``mjDSBL_MULTICCD`` turns it off). Success: inserted to
depth within 1 mm and upright within 2 degrees (predicate ``depth``; the hole bounds x, y).
"""

from __future__ import annotations

from typing import ClassVar

import numpy as np
from pydantic import Field, model_validator

from lfd.world.scene import _RGBA, _box, _set_inertia, _solid
from lfd.world.task import ReleaseRule, SuccessCriteria, TaskBase, register_task
from lfd.world.tasks.hole import add_walled_hole, polygon_sides


class PegInHole(TaskBase):
    diameter: float = Field(0.02, gt=0.003, description="peg diameter, m")
    length: float = Field(0.05, gt=0.005, description="peg length, m")
    mass: float = Field(0.05, gt=0, description="peg mass, kg")
    clearance: float = Field(0.0002, ge=0, description="radial gap between peg and hole (at a facet's centre), m")
    hole_depth: float = Field(0.025, gt=0, description="hole floor to rim, m")
    wall_thickness: float = Field(0.008, gt=0, description="m")
    chamfer: float = Field(0.002, ge=0, description="45-degree lead-in on the rim's inner edge (0: none), m")
    facets: int = Field(24, ge=8, le=96, description="walls of the polygonal hole")
    floor_thickness: float = Field(0.005, gt=0, description="floor plate below {R}, m")
    block_mass: float = Field(0.4, gt=0, description="the hole block (above the sensor's flange), kg")
    start: tuple[float, float, float] = Field(
        (-0.25, 0.10, 0.0), description="peg start [x, y, yaw] in {R} (m, m, rad), standing on the table"
    )
    grasp_height: float = Field(0.038, gt=0, description="grasp centre above the peg's bottom face, m")
    parts_friction: float = Field(0.3, gt=0, description="peg, block and table friction coefficient")
    success: str = Field("depth", description="the registered success predicate (lfd.world.task.SUCCESS)")
    tolerance: SuccessCriteria = SuccessCriteria(pos_tol_mm=1.0, height_tol_mm=1.0, tilt_tol_deg=2.0)
    # let go on the floor, not above it: a peg dropped from the plan's release height sinks into it (docs/tasks.md)
    release: ReleaseRule = ReleaseRule(mode="felt")

    yaw_period: ClassVar[float] = float(2 * np.pi)  # round: any yaw is the same peg (folded to (-pi, pi])
    twist_ok: ClassVar[bool] = False  # a twist of a round peg is felt as nothing but friction
    held_name: ClassVar[str] = "peg"
    fixed_name: ClassVar[str] = "hole block"
    phases: ClassVar[dict[str, tuple[str, str]]] = {"landing": ("insert", "settle"), "seated_hold": ("settle", "open")}

    @model_validator(mode="after")
    def _consistent(self):
        g = self.gripper
        if self.p_W_R[2] - self.floor_thickness <= self.table_height:
            raise ValueError(f"p_W_R z={self.p_W_R[2]} must be above table_height + floor_thickness")
        if self.hole_depth >= self.length:
            raise ValueError(
                f"hole_depth={self.hole_depth} must be below length={self.length} (the seated peg is held)"
            )
        if self.chamfer >= self.wall_thickness or self.chamfer >= self.hole_depth:
            raise ValueError(f"chamfer={self.chamfer} must be smaller than wall_thickness and hole_depth")
        if self.grasp_height - g.pad_height / 2 <= self.hole_depth or self.grasp_height >= self.length:
            raise ValueError(
                f"grasp_height={self.grasp_height}: the pads must stay above the rim "
                f"(hole_depth={self.hole_depth}) and below the peg's top (length={self.length})"
            )
        if g.palm_gap <= self.length - self.grasp_height:
            raise ValueError(
                f"gripper.palm_gap={g.palm_gap} must exceed length - grasp_height (the palm would hit the peg)"
            )
        if g.open_width <= self.diameter + 0.01:
            raise ValueError(f"gripper.open_width={g.open_width} must exceed diameter + 0.01 m")
        return self

    # the generic vocabulary ------------------------------------------------------------------------
    part_start = property(lambda s: s.start)
    part_width = property(lambda s: s.diameter)
    part_height = property(lambda s: s.length)
    part_mass = property(lambda s: s.mass)
    depth = property(lambda s: s.hole_depth)
    friction = property(lambda s: s.parts_friction)
    below_R = property(lambda s: s.floor_thickness)
    hole_half = property(lambda s: s.diameter / 2 + s.clearance)
    outer_half = property(lambda s: s.hole_half + s.wall_thickness)

    # the parts --------------------------------------------------------------------------------------
    def add_fixed_part(self, body) -> None:
        a, ft, outer = self.hole_half, self.floor_thickness, self.outer_half
        _solid(_box(body, "rec_floor", [0, 0, -ft / 2], [outer, outer, ft / 2]), self.friction, _RGBA["receptacle"])
        half_len = outer * np.tan(np.pi / self.facets)  # the walls meet at the outer polygon
        add_walled_hole(
            body, polygon_sides(self.facets), a, half_len, self.wall_thickness, self.depth, self.chamfer, self.friction
        )
        _set_inertia(body, self.block_mass, [0, 0, self.depth / 3], [outer, outer, (self.depth + ft) / 2])

    def add_held_part(self, body) -> None:
        import mujoco

        r, h = self.diameter / 2, self.length
        g = body.add_geom(name="box_geom", type=mujoco.mjtGeom.mjGEOM_CYLINDER, pos=[0, 0, h / 2], size=[r, h / 2, 0])
        _solid(g, self.friction, _RGBA["box"])
        body.explicitinertial = True
        body.mass = float(self.mass)
        body.ipos = [0.0, 0.0, h / 2]
        i_xy = self.mass * (3 * r**2 + h**2) / 12
        body.inertia = [i_xy, i_xy, self.mass * r**2 / 2]


register_task("peg_in_hole", PegInHole)
