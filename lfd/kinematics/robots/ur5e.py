"""The Universal Robots UR5e 6-DoF (``robot=ur5e``): UR's published numbers and the project's URDF.

Sources (docs/robots.md): UR's standard DH table of the UR5e and its link masses and centres of
mass in the DH frames ("DH parameters for calculations of kinematics and dynamics", universal-
robots.com); the inertia tensors (about the CoM, in the DH frames' axes), the joint limits
(+/-2 pi, the elbow +/-pi as MoveIt limits it), 180 deg/s and 150 / 28 N m from
``Universal_Robots_ROS2_Description`` ``config/ur5e/{physical_parameters,joint_limits}.yaml``.

The URDF follows the standard DH chain base * Rz(q1) F1 * Rz(q2) F2 ... Rz(q6) F6 with
F_i = Tz(d_i) Tx(a_i) Rx(alpha_i): joint i+1's origin is F_i, the fixed flange joint to ``tool0`` is
F6, so ``tool0`` is DH frame 6 (z out of the flange) and ``base_link`` DH frame 0 (UR's "base"
frame; ur_description's ``base_link`` is turned pi about z from it). Link i's inertial sits at F_i
applied to UR's CoM (its frame turned by alpha_i). Collision: cylinders along the links, the upper
arm and forearm offset along the joint axes as UR's model (0.138 / 0.007 m). Assumed: armature,
damping and friction as the Gen3's defaults; nominal gains from the link inertias (``joint_gains``).
``assets/ur5e.urdf`` is ``urdf_text()`` with the defaults (``python -m lfd.kinematics.robots.ur5e``).
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import ClassVar

import numpy as np
from pydantic import Field

from lfd.kinematics import urdf as U
from lfd.kinematics.robot import RobotConfig, RobotModel
from lfd.registry import register

PI, HALF_PI = U.PI, U.HALF_PI
ASSET = Path(__file__).parent.parent / "assets" / "ur5e.urdf"

# standard DH (d_i m, a_i m, alpha_i rad) of joints 1..6 (UR)
DH = [
    (0.1625, 0.0, HALF_PI),
    (0.0, -0.425, 0.0),
    (0.0, -0.3922, 0.0),
    (0.1333, 0.0, HALF_PI),
    (0.0997, 0.0, -HALF_PI),
    (0.0996, 0.0, 0.0),
]
MASS = [3.761, 8.058, 2.846, 1.37, 1.3, 0.365]  # kg
COM = [
    (0.0, -0.02561, 0.00193),
    (0.2125, 0.0, 0.11336),
    (0.15, 0.0, 0.0265),
    (0.0, -0.0018, 0.01634),
    (0.0, 0.0018, 0.01634),
    (0.0, 0.0, -0.001159),
]  # m, in DH frame i
# (ixx, ixy, ixz, iyy, iyz, izz) kg m^2 about the CoM, DH frame i's axes
INERTIA = [
    (0.0070021, 7.3e-07, -1.053e-05, 0.00648091, 0.00049994, 0.00657286),
    (0.01505885, -5.4e-05, 5.63e-06, 0.33388086, -1.81e-06, 0.33247207),
    (0.00399632, -1.365e-05, 0.00137272, 0.07879254, -6.6e-06, 0.0784851),
    (0.00165491, -2.82e-06, -4.38e-06, 0.00135962, 0.00010157, 0.00126279),
    (0.00135617, -2.74e-06, 4.44e-06, 0.00127827, -5.048e-05, 0.00096614),
    (0.00018694, 6e-08, -1.7e-07, 0.00018908, -9.2e-07, 0.00025756),
]
BASE_MASS, BASE_RADIUS, BASE_LENGTH = 4.0, 0.06, 0.05  # UR: "this mass might be incorrect"; a cylinder
EFFORT = [150.0] * 3 + [28.0] * 3  # N m
VELOCITY = [PI] * 6  # rad/s (180 deg/s)
Q_LIMITS = [(-2 * PI, 2 * PI), (-2 * PI, 2 * PI), (-PI, PI), (-2 * PI, 2 * PI), (-2 * PI, 2 * PI), (-2 * PI, 2 * PI)]
NAMES = ["shoulder_pan_joint", "shoulder_lift_joint", "elbow_joint", "wrist_1_joint", "wrist_2_joint", "wrist_3_joint"]
LINKS = [
    "base_link",
    "shoulder_link",
    "upper_arm_link",
    "forearm_link",
    "wrist_1_link",
    "wrist_2_link",
    "wrist_3_link",
    "tool0",
]


def _F(i: int):
    """F_i = Tz(d) Tx(a) Rx(alpha) as a URDF origin (xyz, rpy)."""
    d, a, alpha = DH[i]
    return (a, 0.0, d), (alpha, 0.0, 0.0)


def _rx(alpha: float) -> np.ndarray:
    c, s = round(math.cos(alpha), 15) + 0.0, round(math.sin(alpha), 15) + 0.0
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


JOINTS = [
    (
        NAMES[i],
        "revolute",
        LINKS[i],
        LINKS[i + 1],
        *(((0.0, 0.0, 0.0), (0.0, 0.0, 0.0)) if i == 0 else _F(i - 1)),
        Q_LIMITS[i],
        EFFORT[i],
        VELOCITY[i],
    )
    for i in range(6)
]
FLANGE = ("flange_joint", LINKS[6], LINKS[7], *_F(5))
INERTIALS = {
    LINKS[i + 1]: (
        MASS[i],
        tuple(float(x) + 0.0 for x in np.array(_F(i)[0]) + _rx(DH[i][2]) @ COM[i]),
        INERTIA[i],
        (DH[i][2], 0.0, 0.0),
    )
    for i in range(6)
}
_IB = BASE_MASS * (3 * BASE_RADIUS**2 + BASE_LENGTH**2) / 12
INERTIALS["base_link"] = (
    BASE_MASS,
    (0.0, 0.0, BASE_LENGTH / 2),
    (_IB, 0.0, 0.0, _IB, 0.0, BASE_MASS * BASE_RADIUS**2 / 2),
)
# link -> (radius m, segment start, end) in the URDF link frame (after the joint's rotation)
GEOMETRY = {
    "base_link": (0.075, (0.0, 0.0, 0.0), (0.0, 0.0, 0.05)),
    "shoulder_link": (0.06, (0.0, 0.0, 0.1), (0.0, 0.0, 0.1625)),
    "upper_arm_link": (0.054, (0.0, 0.0, 0.138), (-0.425, 0.0, 0.138)),
    "forearm_link": (0.045, (0.0, 0.0, 0.007), (-0.3922, 0.0, 0.007)),
    "wrist_1_link": (0.045, (0.0, 0.0, 0.0), (0.0, 0.0, 0.1333)),
    "wrist_2_link": (0.045, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0997)),
    "wrist_3_link": (0.045, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0996)),
}
ARM = U.ArmSpec(
    name="ur5e",
    base_link=LINKS[0],
    flange_link=LINKS[7],
    joints=JOINTS,
    fixed=[FLANGE],
    inertials=INERTIALS,
    geometry=GEOMETRY,
    material=("ur_grey", "0.7 0.7 0.72 1"),
    header=(
        "     DH, masses, CoMs and ur_description's inertias and limits (docs/robots.md). Continuous joints carry",
    ),
)
# UR's usual start posture with the tool straight down: (0, -90, 90, -90, -90, 0) deg
HOME = [0.0, -HALF_PI, HALF_PI, -HALF_PI, -HALF_PI, 0.0]


def urdf_text(tool_xyz=(0.0, 0.0, 0.120), tool_rpy=(0.0, 0.0, 0.0), continuous_limit: float = 2 * PI) -> str:
    """The UR5e URDF text with the given tool frame."""
    return U.write_urdf(
        ARM,
        tool_xyz,
        tool_rpy,
        continuous_limit,
        "Universal Robots UR5e for lfd, written by lfd/kinematics/robots/ur5e.py from UR's published",
    )


class UR5eConfig(RobotConfig):
    """``robot=ur5e``: the Universal Robots UR5e 6-DoF from UR's published numbers (docs/robots.md)."""

    ASSET: ClassVar[Path] = ASSET
    URDF_TEXT: ClassVar = staticmethod(urdf_text)

    base_link: str = Field(LINKS[0], description="base link {S} (DH frame 0)")
    tool_link: str = Field(LINKS[7], description="flange link {F} (tool0) the task's gripper is mounted on")
    home: list[float] | None = Field(HOME, description="home posture, rad (tool straight down)")
    base_markers: dict[str, tuple[float, float, float]] = Field(
        {
            "S1": (0.085, 0.0, 0.01),
            "S2": (0.0, 0.085, 0.03),
            "S3": (-0.085, 0.0, 0.02),
            "S4": (0.0, -0.085, 0.04),
            "S5": (0.06, 0.06, 0.045),
        },
        description="calibration: markers on the base link in {S}, m",
    )
    export_controller: str = Field(
        "scaled_joint_trajectory_controller", description="export: ur_robot_driver's trajectory controller"
    )


register("robot", "ur5e", params=UR5eConfig)(RobotModel)


if __name__ == "__main__":  # regenerate the asset
    ASSET.write_text(urdf_text())
    print(f"wrote {ASSET}")
