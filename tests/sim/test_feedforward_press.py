"""variable_impedance's wrench feedforward in MuJoCo: the gripper presses on a fixed floor with the
demonstrated force. The controller reads only its own model (lfd.sim.own_model), as in the replay."""

import numpy as np
import pytest

from lfd import registry
from lfd.control.controllers import ControlReference, ControlState, with_robot_gains
from lfd.control.safety import TorqueLimitFilter
from lfd.control.schedule import DemoSchedule
from lfd.kinematics.robot import load_robot, robot_config
from lfd.sim.own_model import OwnModel
from lfd.sim.robot import RobotIndex, add_robot
from lfd.world.scene import ENV
from lfd.world.task import TaskConfig

TASK = TaskConfig()
DT = 1e-3


def _arm_over_floor(q0):
    """Arm + gripper at the origin, the tool pointing down, a fixed slab touching the gripper's lowest point."""
    import mujoco

    spec = mujoco.MjSpec()
    spec.option.timestep = DT
    spec.option.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    spec.option.cone = mujoco.mjtCone.mjCONE_ELLIPTIC
    # no joint friction: static friction would hold any share of the press (the replay's arm has 0.2 N m)
    add_robot(spec, TASK, np.eye(4), robot_config({"frictionloss": [0.0]}))
    m = spec.compile()
    d = mujoco.MjData(m)
    idx = RobotIndex.of(m, TASK)
    d.qpos[idx.qpos] = q0
    mujoco.mj_forward(m, d)
    z_low, xy = np.inf, []
    for g in idx.gripper_geoms:  # the lowest corner of each gripper geom's bounding box
        c, h = m.geom_aabb[g, :3], m.geom_aabb[g, 3:]
        R = d.geom_xmat[g].reshape(3, 3)
        corners = d.geom_xpos[g] + (c + h * np.array(np.meshgrid([-1, 1], [-1, 1], [-1, 1])).reshape(3, -1).T) @ R.T
        z_low = min(z_low, corners[:, 2].min())
        xy.append(d.geom_xpos[g, :2])
    floor = spec.worldbody.add_geom(
        name="slab", type=mujoco.mjtGeom.mjGEOM_BOX, size=[0.08, 0.08, 0.01], pos=[*np.mean(xy, axis=0), z_low - 0.01]
    )
    floor.contype, floor.conaffinity = ENV
    m = spec.compile()
    return m, mujoco.MjData(m), idx, m.geom("slab").id


@pytest.mark.parametrize("force", [5.0])
def test_feedforward_presses_the_floor_with_the_demonstrated_force(force):
    import mujoco

    q0 = load_robot().home
    m, d, idx, floor = _arm_over_floor(q0)
    own = OwnModel(None, TASK)
    own.q[:] = q0
    T0 = own.pose().copy()
    n = 1500
    w_S = np.zeros((n, 6))
    w_S[200:, 2] = -force  # the demonstrations press down from 0.2 s on, at the tool point
    ref = ControlReference(
        dt=DT,
        q_t=np.tile(q0, (n, 1)),
        qd_t=np.zeros((n, 7)),
        T_S_E=np.tile(T0, (n, 1, 1)),
        demo=DemoSchedule(cov_E=np.tile(np.eye(6) * 1e-10, (n, 1, 1)), wrench_S=w_S),
    )
    ctrl = registry.build(
        "controller", with_robot_gains({"name": "variable_impedance", "feedforward": True}, load_robot())
    )
    ctrl.reset(ref)
    filt = TorqueLimitFilter(load_robot().tau_max, ctrl.params.torque_rate_limit, DT)
    d.qpos[idx.qpos] = q0
    fingers = d.qpos[idx.finger_qpos].copy()
    d.ctrl[idx.gripper_act] = fingers[0]
    mujoco.mj_forward(m, d)
    s = ControlState(7, tool=own)
    filt.reset(own.bias(np.zeros(7), fingers, np.zeros(7)))
    f6 = np.zeros(6)
    fz = []
    for k in range(n):
        s.q[:] = d.qpos[idx.qpos]
        s.qd[:] = d.qvel[idx.qvel]
        own.q[:] = s.q
        own.bias(s.qd, d.qpos[idx.finger_qpos], s.bias)
        d.ctrl[idx.motors] = filt(ctrl(k, s))
        mujoco.mj_step(m, d)
        if n - 500 <= k < n - 200:  # settled, before the window ramps out: the floor's normal force, all contacts
            total = 0.0
            for i in range(d.ncon):
                c = d.contact[i]
                if floor in (c.geom1, c.geom2):
                    mujoco.mj_contactForce(m, d, i, f6)
                    total += abs((c.frame.reshape(3, 3).T @ f6[:3])[2])
            fz.append(total)
    assert ctrl.gate[n - 500 : n - 200].min() == 1.0
    assert np.mean(fz) == pytest.approx(force, rel=0.10)
    assert filt.interventions == 0
    assert ctrl.record()["refused_steps"] == 0
