"""Modules whose import registers the built-in implementations and config sections.

Add one line per module that calls ``@register`` or ``register_section``.
"""

BUILTIN_MODULES = [
    "lfd.control.controllers",
    "lfd.calibration.methods",
    "lfd.sim.config",
    "lfd.world.task",
    "lfd.world.robot_error",
    "lfd.synth.demos",
    "lfd.analysis.report",
    "lfd.kinematics.robot",
    "lfd.kinematics.costs",
    "lfd.kinematics.pmp",
    "lfd.placement.optimisers",
    "lfd.stats.regressors",
    "lfd.world.markers",
    "lfd.mocap.filters",
    "lfd.mocap.readers.sources",
]
