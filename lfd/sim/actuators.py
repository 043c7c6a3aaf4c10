"""The simulated arm's actuators: the torque a joint applies lags the command it was sent.

A Gen3 low-level client sends torque commands at 1 kHz; the actuator's current loop applies them
after the link's latency and through its own bandwidth. Modelled as a delay of whole control
periods and a first-order lag per physics step (``robot_error.torque_delay_s`` /
``torque_bandwidth_hz``; with zero delay and an infinite bandwidth the command is applied as sent):

    acts = ActuatorLag(n, delay_steps, bandwidth_hz, dt_physics, tau0)
    acts.command(tau)          # once per control period
    u = acts.advance()         # before every physics step: the torque the joints apply
"""
from __future__ import annotations

import math

import numpy as np


class ActuatorLag:
    def __init__(self, n: int, delay_steps: int, bandwidth_hz: float, dt_physics: float, tau0: np.ndarray):
        if delay_steps < 0 or not bandwidth_hz > 0:
            raise ValueError(f"ActuatorLag: delay_steps={delay_steps}, bandwidth_hz={bandwidth_hz}: expected a delay "
                             ">= 0 and a positive bandwidth")
        self.beta = 1.0 if math.isinf(bandwidth_hz) else 1.0 - math.exp(-2.0 * math.pi * bandwidth_hz * dt_physics)
        self.queue = np.tile(np.asarray(tau0, float), (int(delay_steps) + 1, 1))  # oldest first
        self.k = 0
        self.u = np.asarray(tau0, float).copy()
        self._du = np.zeros(n)

    @property
    def target(self) -> np.ndarray:
        """The command the joints are moving to (the one sent ``delay_steps`` periods ago)."""
        return self.queue[self.k]

    def command(self, tau: np.ndarray) -> None:
        # a ring: the slot of the oldest command takes the newest, the next slot is then the oldest
        self.queue[self.k] = tau
        self.k = (self.k + 1) % len(self.queue)

    def advance(self) -> np.ndarray:
        if self.beta == 1.0:
            self.u[:] = self.target
        else:
            np.subtract(self.target, self.u, out=self._du)
            self._du *= self.beta
            self.u += self._du
        return self.u
