"""The simulated arm's actuators: the torque a joint applies lags the command it was sent.

A Gen3 low-level client sends torque commands at 1 kHz; the actuator's current loop applies them
after the link's latency and through its own bandwidth. Modelled as a delay of whole control
periods (:class:`CommandDelay`, in the runner) and a first-order lag of ``torque_bandwidth_hz``
integrated by MuJoCo at every physics step (:func:`add_lag`: the motor's activation filters its
control exactly, ``dyntype filterexact``); ``robot_error.torque_delay_s`` / ``torque_bandwidth_hz``.
With zero delay and no lag the command is applied as sent.

    delay = CommandDelay(n, delay_steps, tau0)
    delay.command(tau)         # once per control period
    d.ctrl[motors] = delay.target      # the command the joints are moving to
"""

from __future__ import annotations

import math

import numpy as np

from lfd.world.robot_error import NO_LAG_HZ


def add_lag(actuator, bandwidth_hz: float) -> None:
    """Make a torque motor (MjSpec actuator, gain 1) apply its control through a first-order lag."""
    import mujoco

    if not bandwidth_hz > 0:
        raise ValueError(f"actuator lag: bandwidth_hz={bandwidth_hz}: expected a positive value")
    if bandwidth_hz >= NO_LAG_HZ or math.isinf(bandwidth_hz):
        return
    actuator.dyntype = mujoco.mjtDyn.mjDYN_FILTEREXACT
    actuator.dynprm[0] = 1.0 / (2.0 * math.pi * bandwidth_hz)  # time constant, s


class CommandDelay:
    """The last ``delay_steps`` + 1 commands; ``target`` is the one sent ``delay_steps`` periods ago."""

    def __init__(self, n: int, delay_steps: int, tau0: np.ndarray):
        if delay_steps < 0:
            raise ValueError(f"CommandDelay: delay_steps={delay_steps}: expected >= 0")
        self.slots = list(np.tile(np.asarray(tau0, float), (int(delay_steps) + 1, 1)))  # a ring of rows
        self.k = 0
        self.target = self.slots[0]

    def command(self, tau: np.ndarray) -> None:
        # the slot of the oldest command takes the newest, the next slot is then the oldest
        self.slots[self.k][:] = tau
        self.k = (self.k + 1) % len(self.slots)
        self.target = self.slots[self.k]
