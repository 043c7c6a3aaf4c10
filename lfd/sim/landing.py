"""A finer physics step while the released box moves: landings are resolved at a fraction of the step.

A contact is found only once the solids overlap, so a corner that lands at speed v has sunk by up to
v x the physics step before the contact pushes back (a box tumbling off the rim lands a corner at
~0.3 m/s: 0.15 mm at 0.5 ms). Halving the step everywhere doubles the cost of a trial; the box
lands only after the gripper opens, so from then on, while the box's fastest point moves faster than
``replay.landing_speed``, each physics step is split into ``replay.landing_refine`` steps. The
contacts stay the same material (their time constant is physical, ``lfd.world.scene``): only the
detection lag (speed x step) shrinks. The window
opens at the planned release (the finger command before the trial; an online adaptation policy
that opens the gripper earlier lands that box at the plain step).

    ref = LandingRefiner(m, cfg.replay, box_body, cfg.task, k_open)
    ref.update(k, d)      # at the start of control period k: switches the step if needed
    ref.fine              # 1, or replay.landing_refine while refined
    ref.restore()         # after the trial: the model's own step
"""

from __future__ import annotations

import math

import numpy as np


def release_step(grip: np.ndarray) -> int:
    """First control step at which the finger command opens after its last fully closed sample
    (``len(grip)`` if it never closes or never opens)."""
    g = np.asarray(grip, float)
    n = len(g)
    if n == 0 or g.max() <= g[0]:
        return n
    k = int(np.flatnonzero(g >= g.max())[-1]) + 1
    return k if k < n else n


class LandingRefiner:
    """Switches ``m.opt.timestep`` between the trial's step and ``1 / replay.landing_refine`` of it, from
    control step ``k_open`` on, by the box's speed (the
    speed of its centre + its angular speed x the distance from the centre to a corner)."""

    def __init__(self, m, replay, box_body: int, task, k_open: int):
        import mujoco

        self.m = m
        self.factor = int(replay.landing_refine)
        self.speed = float(replay.landing_speed)
        jnt = int(m.body_jntadr[box_body])
        if jnt < 0 or m.jnt_type[jnt] != mujoco.mjtJoint.mjJNT_FREE:
            raise ValueError("LandingRefiner: the box body has no free joint")
        self.dof = int(m.jnt_dofadr[jnt])
        self.radius = float(np.hypot(task.part_width / np.sqrt(2), task.part_height))  # {B} is the bottom face's centre
        self.k_open = int(k_open) if self.factor > 1 else 1 << 62
        self.dt0 = replay.timestep / replay.physics_substeps
        self.fine = 1
        self.refined_steps = 0  # control periods run at the finer step

    def update(self, k: int, d) -> None:
        if k < self.k_open:
            return
        v = d.qvel[self.dof : self.dof + 6]
        s = math.sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]) + self.radius * math.sqrt(
            v[3] * v[3] + v[4] * v[4] + v[5] * v[5]
        )
        want = self.factor if s > self.speed else 1
        if want != self.fine:
            self._set(want)
        if want > 1:
            self.refined_steps += 1

    def _set(self, f: int) -> None:
        self.m.opt.timestep = self.dt0 / f  # the contacts stay what they are: only their integration is finer
        self.fine = f

    def restore(self) -> None:
        if self.fine != 1:
            self._set(1)


def landing_steps(m, d, f: int, rows: np.ndarray, sensor: np.ndarray, update_pen) -> None:
    """The physics of one control period at ``f`` x its steps (``mj_step1`` done): ``rows`` (sub, 6) get
    the mean support reaction of each group of ``f`` steps (one physics slot of the F/T signal), the
    penetration tracker sees every step."""
    import mujoco

    acc = np.zeros(6)
    for j in range(len(rows)):
        acc[:] = 0.0
        for i in range(f):
            if j == 0 and i == 0:
                mujoco.mj_step2(m, d)
            else:
                mujoco.mj_step(m, d)
            acc += d.sensordata[sensor]
            update_pen(d)
        rows[j] = acc / f
