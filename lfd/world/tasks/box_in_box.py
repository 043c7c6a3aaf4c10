"""The default task ``box_in_box``: the paper's square box into an open-top receptacle.

A 50 mm square box (50 mm tall) goes into an open-top receptacle with 1 mm of clearance per side (a
52 mm square hole, 25 mm deep) whose rim has a 3 mm 45-degree lead-in. A box that arrives within
about clearance + chamfer = 4 mm of the hole's centre is guided in by the compliant hand; one
arriving further off lands on the rim. So a few millimetres of in-hand offset decide success. The
square looks the same every 90 degrees, and a twist about the vertical while seated is felt as a
z-torque at {R} (the demonstrations' haptic signature).
"""

from __future__ import annotations

from typing import ClassVar

import numpy as np
from pydantic import Field, model_validator

from lfd.world.scene import _RGBA, _box, _set_inertia, _solid
from lfd.world.task import TaskBase, register_task
from lfd.world.tasks.hole import add_walled_hole


class BoxInBox(TaskBase):
    box_size: float = Field(0.05, gt=0.005, description="box edge (square section), m")
    box_height: float = Field(0.05, gt=0.005, description="box height, m")
    box_mass: float = Field(0.1, gt=0, description="kg")
    clearance: float = Field(0.001, ge=0, description="gap per side between box and receptacle walls, m")
    wall_height: float = Field(0.025, gt=0, description="receptacle inner depth (floor to rim), m")
    wall_thickness: float = Field(0.008, gt=0, description="m")
    chamfer: float = Field(0.003, ge=0, description="45-degree lead-in on the rim's inner edge (0: none), m")
    floor_thickness: float = Field(0.005, gt=0, description="receptacle floor plate, below {R}, m")
    receptacle_mass: float = Field(0.4, gt=0, description="receptacle (above the sensor's measuring flange), kg")
    box_start: tuple[float, float, float] = Field(
        (-0.25, 0.10, 0.0), description="box start [x, y, yaw] in {R} (m, m, rad), on the table"
    )
    grasp_height: float = Field(0.038, gt=0, description="grasp centre above the box's bottom face, m")
    friction_box: float = Field(0.3, gt=0, description="box, receptacle and table friction coefficient")

    yaw_period: ClassVar[float] = float(np.pi / 2)  # the square box looks the same every 90 deg
    twist_ok: ClassVar[bool] = True
    held_name: ClassVar[str] = "box"
    fixed_name: ClassVar[str] = "receptacle"
    phases: ClassVar[dict[str, tuple[str, str]]] = {"landing": ("insert", "settle"), "seated_hold": ("twist", "twist")}

    @model_validator(mode="after")
    def _consistent(self):
        g = self.gripper
        if self.p_W_R[2] - self.floor_thickness <= self.table_height:
            raise ValueError(
                f"p_W_R z={self.p_W_R[2]} must be above table_height + floor_thickness="
                f"{self.table_height + self.floor_thickness}"
            )
        if self.wall_height >= self.box_height:
            raise ValueError(
                f"wall_height={self.wall_height} must be below box_height={self.box_height} "
                "(the seated box must stick out to be grasped)"
            )
        if self.chamfer >= self.wall_thickness or self.chamfer >= self.wall_height:
            raise ValueError(f"chamfer={self.chamfer} must be smaller than wall_thickness and wall_height")
        if self.grasp_height - g.pad_height / 2 <= self.wall_height:
            raise ValueError(
                f"grasp_height={self.grasp_height}: the finger pads (bottom at grasp_height - "
                f"pad_height/2={self.grasp_height - g.pad_height / 2:.4f}) must stay above the rim "
                f"(wall_height={self.wall_height}) when the box is seated"
            )
        if self.grasp_height >= self.box_height:
            raise ValueError(f"grasp_height={self.grasp_height} must be below box_height={self.box_height}")
        if g.palm_gap <= self.box_height - self.grasp_height:
            raise ValueError(
                f"gripper.palm_gap={g.palm_gap} must exceed box_height - grasp_height="
                f"{self.box_height - self.grasp_height:.4f} (the palm would hit the box)"
            )
        if g.open_width <= self.box_size + 0.01:
            raise ValueError(f"gripper.open_width={g.open_width} must exceed box_size + 0.01 m")
        return self

    # the generic vocabulary ------------------------------------------------------------------------
    part_start = property(lambda s: s.box_start)
    part_width = property(lambda s: s.box_size)
    part_height = property(lambda s: s.box_height)
    part_mass = property(lambda s: s.box_mass)
    depth = property(lambda s: s.wall_height)
    friction = property(lambda s: s.friction_box)
    below_R = property(lambda s: s.floor_thickness)

    @property
    def inner_half(self) -> float:
        """Half-width of the receptacle's square hole, m."""
        return self.box_size / 2 + self.clearance

    hole_half = inner_half
    outer_half = property(lambda s: s.inner_half + s.wall_thickness)

    # the parts --------------------------------------------------------------------------------------
    def add_fixed_part(self, body) -> None:
        b, H, ft = self.inner_half, self.wall_height, self.floor_thickness
        outer = b + self.wall_thickness
        _solid(_box(body, "rec_floor", [0, 0, -ft / 2], [outer, outer, ft / 2]), self.friction_box, _RGBA["receptacle"])
        sides = (("px", 0.0), ("py", np.pi / 2), ("nx", np.pi), ("ny", -np.pi / 2))
        add_walled_hole(body, sides, b, outer, self.wall_thickness, H, self.chamfer, self.friction_box)
        _set_inertia(body, self.receptacle_mass, [0, 0, H / 3], [outer, outer, (H + ft) / 2])

    def add_held_part(self, body) -> None:
        half = [self.box_size / 2, self.box_size / 2, self.box_height / 2]
        _solid(_box(body, "box_geom", [0, 0, self.box_height / 2], half), self.friction_box, _RGBA["box"])
        _set_inertia(body, self.box_mass, [0, 0, self.box_height / 2], half)


register_task("box_in_box", BoxInBox)
