"""The Kinova Gen3 7-DoF (``robot=gen3``, the default): Kinova's published numbers, the project's URDF
written from them, and the robot config's Gen3 defaults.

Source of every number: ../shared/reference/kinova_gen3.md (Kinova ``kortex_description``
``gen3_macro.xacro`` and the user guide; docs/robots.md). Differences from Kinova's file, on purpose:
exact pi and pi/2 (Kinova writes 3.1416 / 1.5708: about 1.6e-5 m / 1.6e-5 rad at the flange); the
continuous joints 1, 3, 5, 7 carry limits -/+ ``continuous_limit`` (default 2 pi, the cable-managed
ros2_kortex option); cylinders instead of meshes; the ``tool_frame`` {E} 0.120 m along z of
``end_effector_link`` (the tool point of a Robotiq 2F-85).

Assumed (Kinova publishes none): joint armature 0.1 kg m^2, damping 0.5 N m s/rad, the Coulomb
friction left under the joint-torque loop 0.2 N m on the large actuators (J1-4) and 0.1 on the small
(J5-7). The controller rate is the low-level servoing's 1 kHz. ``assets/gen3.urdf`` is
``urdf_text()`` with the defaults (``python -m lfd.kinematics.robots.gen3`` rewrites it; a test checks).
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import ClassVar

from pydantic import Field, model_validator

from lfd.kinematics import urdf as U
from lfd.kinematics.robot import RobotConfig, RobotModel
from lfd.registry import register

PI, HALF_PI = U.PI, U.HALF_PI
ASSET = Path(__file__).parent.parent / "assets" / "gen3.urdf"

# name, type, parent, child, xyz, rpy, (lower, upper) or None, effort N*m, velocity rad/s
JOINTS = [
    ("joint_1", "continuous", "base_link", "shoulder_link", (0, 0, 0.15643), (PI, 0, 0), None, 39, 1.3963),
    (
        "joint_2",
        "revolute",
        "shoulder_link",
        "half_arm_1_link",
        (0, 0.005375, -0.12838),
        (HALF_PI, 0, 0),
        (-2.24, 2.24),
        39,
        1.3963,
    ),
    (
        "joint_3",
        "continuous",
        "half_arm_1_link",
        "half_arm_2_link",
        (0, -0.21038, -0.006375),
        (-HALF_PI, 0, 0),
        None,
        39,
        1.3963,
    ),
    (
        "joint_4",
        "revolute",
        "half_arm_2_link",
        "forearm_link",
        (0, 0.006375, -0.21038),
        (HALF_PI, 0, 0),
        (-2.57, 2.57),
        39,
        1.3963,
    ),
    (
        "joint_5",
        "continuous",
        "forearm_link",
        "spherical_wrist_1_link",
        (0, -0.20843, -0.006375),
        (-HALF_PI, 0, 0),
        None,
        9,
        1.2218,
    ),
    (
        "joint_6",
        "revolute",
        "spherical_wrist_1_link",
        "spherical_wrist_2_link",
        (0, 0.00017505, -0.10593),
        (HALF_PI, 0, 0),
        (-2.09, 2.09),
        9,
        1.2218,
    ),
    (
        "joint_7",
        "continuous",
        "spherical_wrist_2_link",
        "bracelet_link",
        (0, -0.10593, -0.00017505),
        (-HALF_PI, 0, 0),
        None,
        9,
        1.2218,
    ),
]
EE_JOINT = ("end_effector", "bracelet_link", "end_effector_link", (0, 0, -0.061525), (PI, 0, 0))

# link: mass kg, com xyz m, (ixx, ixy, ixz, iyy, iyz, izz) kg m^2 about the CoM
INERTIALS = {
    "base_link": (1.697, (-0.000648, -0.000166, 0.084487), (0.004622, 9e-06, 6e-05, 0.004495, 9e-06, 0.002079)),
    "shoulder_link": (1.3773, (-2.3e-05, -0.010364, -0.07336), (0.00457, 1e-06, 2e-06, 0.004831, 0.000448, 0.001409)),
    "half_arm_1_link": (1.1636, (-4.4e-05, -0.09958, -0.013278), (0.011088, 5e-06, 0, 0.001072, -0.000691, 0.011255)),
    "half_arm_2_link": (1.1636, (-4.4e-05, -0.006641, -0.117892), (0.010932, 0, -7e-06, 0.011127, 0.000606, 0.001043)),
    "forearm_link": (0.9302, (-1.8e-05, -0.075478, -0.015006), (0.008147, -1e-06, 0, 0.000631, -0.0005, 0.008316)),
    "spherical_wrist_1_link": (0.6781, (1e-06, -0.009432, -0.063883), (0.001596, 0, 0, 0.001607, 0.000256, 0.000399)),
    "spherical_wrist_2_link": (0.6781, (1e-06, -0.045483, -0.00965), (0.001641, 0, 0, 0.00041, -0.000278, 0.001641)),
    "bracelet_link": (0.364, (-9.3e-05, 0.000132, -0.022905), (0.000214, 0, 1e-06, 0.000223, -2e-06, 0.00024)),
}

# simple geometry: link -> (radius, segment start xyz, segment end xyz) in the link frame;
# a cylinder spans the segment (from the link's joint to the next joint's origin)
GEOMETRY = {
    "base_link": (0.050, (0, 0, 0.0), (0, 0, 0.15643)),
    "shoulder_link": (0.050, (0, 0, 0.0), (0, 0.005375, -0.12838)),
    "half_arm_1_link": (0.045, (0, 0, 0.0), (0, -0.21038, -0.006375)),
    "half_arm_2_link": (0.045, (0, 0, 0.0), (0, 0.006375, -0.21038)),
    "forearm_link": (0.045, (0, 0, 0.0), (0, -0.20843, -0.006375)),
    "spherical_wrist_1_link": (0.040, (0, 0, 0.0), (0, 0.00017505, -0.10593)),
    "spherical_wrist_2_link": (0.040, (0, 0, 0.0), (0, -0.10593, -0.00017505)),
    "bracelet_link": (0.040, (0, 0, 0.0), (0, 0, -0.061525)),
}

ARM = U.ArmSpec(
    name="gen3",
    base_link="base_link",
    flange_link="end_effector_link",
    joints=JOINTS,
    fixed=[EE_JOINT],
    inertials=INERTIALS,
    geometry=GEOMETRY,
    material=("gen3_grey", "0.75 0.75 0.78 1"),
    header=("     numbers (../shared/reference/kinova_gen3.md). Exact pi. Continuous joints carry",),
)

# Kinova's "Home" posture (0, 15, 180, 230, 0, 55, 90) deg (joint 4 as the signed -130 deg) with the
# wrist (joint 6) at -35 deg instead of 55 so that the tool points straight down (z_E = -z_S) at
# about (0.29, 0, 0.15) m in {S}: the tasks here grasp from above.
HOME = [round(math.radians(a), 6) for a in (0.0, 15.0, 180.0, -130.0, 0.0, -35.0, 90.0)]
# markers on the base link, in {S}: around the base cylinder (r = 0.05 m), asymmetric heights
BASE_MARKERS = {
    "S1": (0.060, 0.000, 0.040),
    "S2": (0.000, 0.060, 0.090),
    "S3": (-0.060, 0.000, 0.060),
    "S4": (0.000, -0.060, 0.120),
    "S5": (0.045, 0.045, 0.140),
}


def urdf_text(tool_xyz=(0.0, 0.0, 0.120), tool_rpy=(0.0, 0.0, 0.0), continuous_limit: float = 2 * PI) -> str:
    """The Gen3 URDF text with the given tool frame and continuous-joint limits."""
    return U.write_urdf(
        ARM,
        tool_xyz,
        tool_rpy,
        continuous_limit,
        "Kinova Gen3 7-DoF for lfd, written by lfd/kinematics/robots/gen3.py from Kinova's published",
    )


class Gen3Config(RobotConfig):
    """``robot=gen3``: the Kinova Gen3 7-DoF from Kinova's published numbers (docs/robots.md)."""

    ASSET: ClassVar[Path] = ASSET
    URDF_TEXT: ClassVar = staticmethod(urdf_text)

    base_link: str = Field("base_link", description="base link {S}")
    tool_link: str = Field("end_effector_link", description="flange link {F} the task's gripper is mounted on")
    home: list[float] | None = Field(
        HOME, description="home posture, rad (Kinova's Home, wrist turned so the tool points down)"
    )
    frictionloss: list[float] = Field(
        [0.2] * 4 + [0.1] * 3,
        description="replay: joint Coulomb friction, N m (assumed: J1-4 large, J5-7 small actuators)",
    )
    stiffness: list[float] | None = Field([300.0] * 4 + [100.0] * 3, description="nominal joint impedance K, N m/rad")
    impedance_damping: list[float] | None = Field(
        [20.0] * 4 + [4.0] * 3, description="nominal joint impedance D, N m s/rad"
    )
    null_damping: list[float] | None = Field(
        [2.0] * 4 + [0.5] * 3, description="nominal null-space damping of the Cartesian controllers, N m s/rad"
    )
    qdd_max: list[float] | None = Field(
        [1.0] * 4 + [10.0] * 3,
        description="joint acceleration limits the export checks, rad/s^2 (ros2_kortex "
        "kortex_description/arms/gen3/7dof/config/joint_limits.yaml)",
    )
    base_markers: dict[str, tuple[float, float, float]] = Field(
        BASE_MARKERS, description="calibration: markers on the base link in {S}, m"
    )
    export_controller: str = Field(
        "joint_trajectory_controller", description="export: ros2_kortex's joint_trajectory_controller"
    )

    @model_validator(mode="before")
    @classmethod
    def _before_the_kind(cls, raw):
        """The robot section of runs made before the robot kind: ``end_effector_link``, frictionloss (J1-4, J5-7)."""
        if isinstance(raw, dict):
            raw = dict(raw)
            if "end_effector_link" in raw:
                raw.setdefault("tool_link", raw.pop("end_effector_link"))
            v = raw.get("frictionloss")
            if isinstance(v, (list, tuple)) and len(v) == 2:
                raw["frictionloss"] = [v[0]] * 4 + [v[1]] * 3
        return raw


register("robot", "gen3", params=Gen3Config)(RobotModel)


if __name__ == "__main__":  # regenerate the asset
    ASSET.write_text(urdf_text())
    print(f"wrote {ASSET}")
