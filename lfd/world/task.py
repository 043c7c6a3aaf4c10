"""The task scene shared by the synthetic demonstrations and the robot replay (section ``task``).

Frames: {W} mocap world (z up, floor), {R} receptacle = F/T sensor site (origin at the centre of the
receptacle's inner floor, z up), {B} box (centre of its bottom face, z up), {G} gripper tool frame
(grasp centre between the fingertips, z = approach direction, x = finger-opening direction).
Lengths in m, angles in rad, masses in kg, forces in N.

Default geometry: a 50 mm square box (50 mm tall) goes into an open-top receptacle with 1 mm of
clearance per side (a 52 mm square hole, 25 mm deep) whose rim has a 3 mm 45-degree lead-in. A box
that arrives within about clearance + chamfer = 4 mm of the hole's centre is guided in by the
compliant hand; one arriving further off lands on the rim. So a few millimetres of in-hand offset
decide success. The geometry is built by ``lfd.world.scene.build_scene``.
"""
from __future__ import annotations

from pydantic import Field, model_validator

from lfd.registry import Params, register_section


class GripperGeometry(Params):
    """The parallel-jaw gripper (hand-held for demos; the robot's own gripper has the same geometry)."""

    open_width: float = Field(0.085, gt=0, description="gap between the finger pads when fully open, m")
    pad_thickness: float = Field(0.005, gt=0, description="finger pad thickness along x, m")
    pad_width: float = Field(0.022, gt=0, description="finger pad width along y, m")
    pad_height: float = Field(0.016, gt=0, description="finger pad height along z, centred on {G}, m")
    palm_gap: float = Field(0.022, gt=0, description="palm underside above the grasp centre, m")
    palm_mass: float = Field(0.25, gt=0, description="palm + handle mass, kg")
    finger_mass: float = Field(0.02, gt=0, description="kg per finger")
    grip_force: float = Field(24.0, gt=0, description="closing force of the coupled fingers (N); each pad squeezes with half")
    finger_kp: float = Field(2000.0, gt=0, description="finger position servo stiffness, N/m")
    friction: float = Field(1.0, gt=0, description="pad friction coefficient (rubber)")


class TaskConfig(Params):
    table_height: float = Field(0.75, gt=0, description="table top above the floor, m")
    p_W_R: tuple[float, float, float] = Field((0.0, 0.0, 0.80), description="{R} origin in {W}, m")
    yaw_W_R: float = Field(0.0, description="yaw of {R} about the vertical, rad")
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
    gripper: GripperGeometry = GripperGeometry()

    @model_validator(mode="after")
    def _consistent(self):
        g = self.gripper
        if self.p_W_R[2] - self.floor_thickness <= self.table_height:
            raise ValueError(f"p_W_R z={self.p_W_R[2]} must be above table_height + floor_thickness="
                             f"{self.table_height + self.floor_thickness}")
        if self.wall_height >= self.box_height:
            raise ValueError(f"wall_height={self.wall_height} must be below box_height={self.box_height} "
                             "(the seated box must stick out to be grasped)")
        if self.chamfer >= self.wall_thickness or self.chamfer >= self.wall_height:
            raise ValueError(f"chamfer={self.chamfer} must be smaller than wall_thickness and wall_height")
        if self.grasp_height - g.pad_height / 2 <= self.wall_height:
            raise ValueError(f"grasp_height={self.grasp_height}: the finger pads (bottom at grasp_height - "
                             f"pad_height/2={self.grasp_height - g.pad_height / 2:.4f}) must stay above the rim "
                             f"(wall_height={self.wall_height}) when the box is seated")
        if self.grasp_height >= self.box_height:
            raise ValueError(f"grasp_height={self.grasp_height} must be below box_height={self.box_height}")
        if g.palm_gap <= self.box_height - self.grasp_height:
            raise ValueError(f"gripper.palm_gap={g.palm_gap} must exceed box_height - grasp_height="
                             f"{self.box_height - self.grasp_height:.4f} (the palm would hit the box)")
        if g.open_width <= self.box_size + 0.01:
            raise ValueError(f"gripper.open_width={g.open_width} must exceed box_size + 0.01 m")
        return self

    # derived geometry -------------------------------------------------------------------------
    @property
    def inner_half(self) -> float:
        """Half-width of the receptacle's square hole, m."""
        return self.box_size / 2 + self.clearance


register_section("task", TaskConfig)
