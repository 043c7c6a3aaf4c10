"""The simulated actuators: a command reaches the joint one control period late and through a first-order
lag of the drawn bandwidth, integrated by MuJoCo."""

import math

import numpy as np

from lfd.sim.actuators import CommandDelay
from lfd.sim.true_arm import draw_sim_robot
from lfd.world.robot_error import RobotError
from lfd.world.task import TaskConfig


def test_a_command_arrives_delay_steps_later():
    delay = CommandDelay(2, 2, np.zeros(2))
    seen = []
    for k in range(1, 6):
        delay.command(np.full(2, float(k)))
        seen.append(float(delay.target[0]))
    assert seen == [0.0, 0.0, 1.0, 2.0, 3.0]
    none = CommandDelay(1, 0, np.zeros(1))
    none.command(np.array([4.0]))
    assert none.target[0] == 4.0


def test_the_applied_torque_lags_the_command_by_the_bandwidth():
    import mujoco

    from lfd.sim.robot import add_robot

    truth = draw_sim_robot(RobotError(torque_bandwidth_hz=200.0), np.eye(4))
    spec = mujoco.MjSpec()
    spec.option.timestep = 0.0005
    add_robot(spec, TaskConfig(), np.eye(4), truth=truth)
    m = spec.compile()
    d = mujoco.MjData(m)
    motor = m.actuator("robot/motor_joint_5").id
    assert m.na == 7 and m.actuator_dyntype[motor] == mujoco.mjtDyn.mjDYN_FILTEREXACT
    d.ctrl[motor] = 2.0
    tau_c = 1.0 / (2 * math.pi * 200.0)
    forces = []
    for _ in range(8):
        mujoco.mj_step(m, d)
        forces.append(d.act[m.actuator_actadr[motor]])
    t = 0.0005 * np.arange(1, 9)
    np.testing.assert_allclose(forces, 2.0 * (1 - np.exp(-t / tau_c)), rtol=1e-9)
    # no lag at the config's upper bound: the motor applies its control as sent
    spec = mujoco.MjSpec()
    add_robot(spec, TaskConfig(), np.eye(4), truth=draw_sim_robot(RobotError(torque_bandwidth_hz=1e5), np.eye(4)))
    assert spec.compile().na == 0
