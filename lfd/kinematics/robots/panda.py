"""The Franka Emika Panda 7-DoF (``robot=panda``): Franka's published numbers and the project's URDF.

Sources (docs/robots.md): the kinematics are Franka's published modified (Craig) DH table (FCI
documentation, "Robot and interface specifications"), written as ``franka_description`` writes them
(``panda_joint1..7``, ``panda_link0..8``, the flange ``panda_link8`` 0.107 m along z of link 7); the
joint position, velocity, acceleration and torque limits are Franka's datasheet values; the inertials
are those ``franka_description`` ships (``robots/fer/inertials.yaml``: the identification of Gaz et
al. 2019, not official Franka values). Collision geometry: one cylinder per link from its joint to
the next (links whose next joint sits at their origin have none). The tool frame {E} is turned -pi/4
about z_F as Franka mounts its hand. Assumed: armature, damping and friction as the Gen3's defaults;
the nominal gains from the link inertias (``lfd.kinematics.joint_gains``). ``assets/panda.urdf`` is
``urdf_text()`` with the defaults (``python -m lfd.kinematics.robots.panda`` rewrites it; a test checks).
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import ClassVar

from pydantic import Field

from lfd.kinematics import urdf as U
from lfd.kinematics.robot import RobotConfig, RobotModel
from lfd.registry import register

PI, HALF_PI = U.PI, U.HALF_PI
ASSET = Path(__file__).parent.parent / "assets" / "panda.urdf"

# modified DH (a_{i-1} m, d_i m, alpha_{i-1} rad) of joints 1..7 and the flange (Franka FCI)
DH = [
    (0.0, 0.333, 0.0),
    (0.0, 0.0, -HALF_PI),
    (0.0, 0.316, HALF_PI),
    (0.0825, 0.0, HALF_PI),
    (-0.0825, 0.384, -HALF_PI),
    (0.0, 0.0, HALF_PI),
    (0.088, 0.0, HALF_PI),
    (0.0, 0.107, 0.0),
]
Q_LIMITS = [
    (-2.8973, 2.8973),
    (-1.7628, 1.7628),
    (-2.8973, 2.8973),
    (-3.0718, -0.0698),
    (-2.8973, 2.8973),
    (-0.0175, 3.7525),
    (-2.8973, 2.8973),
]
EFFORT = [87.0] * 4 + [12.0] * 3  # N m
VELOCITY = [2.175] * 4 + [2.61] * 3  # rad/s
ACCELERATION = [15.0, 7.5, 10.0, 12.5, 15.0, 20.0, 20.0]  # rad/s^2 (Franka's datasheet; not in a URDF)


def _origin(a, d, alpha):
    """Rx(alpha) Tx(a) Tz(d) as a URDF origin (xyz, rpy), exact where alpha is a multiple of pi/2."""
    c, s = round(math.cos(alpha), 15) + 0.0, round(math.sin(alpha), 15) + 0.0
    return (a, -d * s + 0.0, d * c), (alpha, 0.0, 0.0)


LINKS = [f"panda_link{i}" for i in range(9)]
JOINTS = [
    (f"panda_joint{i + 1}", "revolute", LINKS[i], LINKS[i + 1], *_origin(*DH[i]), Q_LIMITS[i], EFFORT[i], VELOCITY[i])
    for i in range(7)
]
FLANGE = ("panda_joint8", LINKS[7], LINKS[8], *_origin(*DH[7]))

# link: mass kg, CoM xyz m, (ixx, ixy, ixz, iyy, iyz, izz) kg m^2 (franka_description robots/fer/inertials.yaml)
INERTIALS = {
    "panda_link0": (
        0.629769,
        (-0.041018, -0.00014, 0.049974),
        (0.00315, 8.2904e-07, 0.00015, 0.00388, 8.2299e-06, 0.004285),
    ),
    "panda_link1": (
        4.970684,
        (0.003875, 0.002081, -0.04762),
        (0.70337, -0.000139, 0.006772, 0.70661, 0.019169, 0.009117),
    ),
    "panda_link2": (
        0.646926,
        (-0.003141, -0.02872, 0.003495),
        (0.007962, -0.003925, 0.010254, 0.02811, 0.000704, 0.025995),
    ),
    "panda_link3": (
        3.228604,
        (0.027518, 0.039252, -0.066502),
        (0.037242, -0.004761, -0.011396, 0.036155, -0.012805, 0.01083),
    ),
    "panda_link4": (
        3.587895,
        (-0.05317, 0.104419, 0.027454),
        (0.025853, 0.007796, -0.001332, 0.019552, 0.008641, 0.028323),
    ),
    "panda_link5": (
        1.225946,
        (-0.011953, 0.041065, -0.038437),
        (0.035549, -0.002117, -0.004037, 0.029474, 0.000229, 0.008627),
    ),
    "panda_link6": (
        1.666555,
        (0.060149, -0.014117, -0.010517),
        (0.001964, 0.000109, -0.001158, 0.004354, 0.000341, 0.005433),
    ),
    "panda_link7": (
        0.735522,
        (0.010517, -0.004252, 0.061597),
        (0.012516, -0.000428, -0.001196, 0.010027, -0.000741, 0.004815),
    ),
}


def _geometry() -> dict:
    """A cylinder per link from its origin to the next joint's (none where that is zero long)."""
    out = {"panda_link0": (0.06, (0.0, 0.0, 0.0), (0.0, 0.0, 0.333))}
    for (_, _, parent, _, xyz, *_), r in zip(
        JOINTS[1:] + [(None, None, LINKS[7], None, FLANGE[3])], (0.06, 0.06, 0.06, 0.06, 0.05, 0.05, 0.04), strict=True
    ):
        if math.hypot(*xyz) > 1e-9:
            out[parent] = (r, (0.0, 0.0, 0.0), xyz)
    return out


ARM = U.ArmSpec(
    name="panda",
    base_link=LINKS[0],
    flange_link=LINKS[8],
    joints=JOINTS,
    fixed=[FLANGE],
    inertials=INERTIALS,
    geometry=_geometry(),
    material=("panda_white", "0.92 0.92 0.92 1"),
    header=("     modified DH and limits, franka_description's inertials (docs/robots.md). Continuous joints carry",),
)
# Franka's "ready" posture: the flange points straight down in front of the base
HOME = [0.0, -PI / 4, 0.0, -3 * PI / 4, 0.0, HALF_PI, PI / 4]


def urdf_text(tool_xyz=(0.0, 0.0, 0.120), tool_rpy=(0.0, 0.0, -PI / 4), continuous_limit: float = 2 * PI) -> str:
    """The Panda URDF text with the given tool frame."""
    return U.write_urdf(
        ARM,
        tool_xyz,
        tool_rpy,
        continuous_limit,
        "Franka Emika Panda for lfd, written by lfd/kinematics/robots/panda.py from Franka's published",
    )


class PandaConfig(RobotConfig):
    """``robot=panda``: the Franka Emika Panda from Franka's published numbers (docs/robots.md)."""

    ASSET: ClassVar[Path] = ASSET
    URDF_TEXT: ClassVar = staticmethod(urdf_text)

    base_link: str = Field(LINKS[0], description="base link {S}")
    tool_link: str = Field(LINKS[8], description="flange link {F} the task's gripper is mounted on")
    tool_rpy: tuple[float, float, float] = Field(
        (0.0, 0.0, -PI / 4), description="{E} orientation in {F}, rad (as Franka mounts its hand)"
    )
    home: list[float] | None = Field(HOME, description="home posture, rad (Franka's ready pose)")
    qdd_max: list[float] | None = Field(
        ACCELERATION,
        description="joint acceleration limits the export checks, rad/s^2 (Franka's datasheet, FCI "
        "'Robot and interface specifications')",
    )
    base_markers: dict[str, tuple[float, float, float]] = Field(
        {
            "S1": (0.12, 0.0, 0.04),
            "S2": (0.0, 0.11, 0.09),
            "S3": (-0.16, 0.0, 0.06),
            "S4": (0.0, -0.11, 0.12),
            "S5": (0.09, 0.08, 0.14),
        },
        description="calibration: markers on the base link in {S}, m",
    )
    export_controller: str = Field("joint_trajectory_controller", description="export: a franka_ros2 controller")


register("robot", "panda", params=PandaConfig)(RobotModel)


if __name__ == "__main__":  # regenerate the asset
    ASSET.write_text(urdf_text())
    print(f"wrote {ASSET}")
