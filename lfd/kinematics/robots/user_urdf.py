"""``robot=urdf robot.urdf=PATH robot.base_link=... robot.tool_link=...``: any serial arm from its URDF.

``RobotModel`` refuses, in one line naming the link or joint, a URDF that is not a serial chain of
revolute/continuous joints between the two links, a revolute joint without position limits, a joint
without velocity/effort limits (each can be given in the config instead), or a moving link without an
inertial mass (the replay needs one).
"""

from __future__ import annotations

from lfd.kinematics.robot import RobotConfig, RobotModel
from lfd.registry import register


class UrdfConfig(RobotConfig):
    """``robot=urdf``: a URDF the user brings; ``urdf`` and ``tool_link`` must be given (checked when the
    robot is built, so that every option composes with its defaults), every other field as the model says."""


register("robot", "urdf", params=UrdfConfig)(RobotModel)
