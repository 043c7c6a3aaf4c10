"""Joint-level controllers for the replay (kind ``controller``) and the torque-limit safety filter.

    from lfd.control import TorqueLimitFilter
    from lfd.control.controllers import JointImpedance, CartesianImpedance

Controllers compute a desired joint torque from the controller's own view of the robot (measured
joints, model gravity, model Jacobian); the runner (``lfd.sim.trial``) always passes the result
through a :class:`TorqueLimitFilter` before it reaches the motors.
"""

from lfd.control.safety import TorqueLimitFilter

__all__ = ["TorqueLimitFilter"]
