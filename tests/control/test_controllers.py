"""Controller laws on plain arrays and their parameter validation."""

import numpy as np
import pytest

from lfd import registry
from lfd.control.controllers import (
    ControlReference,
    ControlState,
    JointImpedance,
    JointImpedanceParams,
    with_robot_gains,
)
from lfd.errors import ConfigError
from lfd.kinematics.robot import load_robot


def test_joint_impedance_law():
    c = registry.build("controller", with_robot_gains({"name": "joint_impedance"}, load_robot()))
    assert isinstance(c, JointImpedance)
    n = 3
    q_t = np.tile(np.linspace(0, 0.6, 7), (n, 1))
    c.reset(ControlReference(dt=1e-3, q_t=q_t, qd_t=np.ones((n, 7))))
    s = ControlState()
    s.q[:] = 0.1
    s.qd[:] = 0.2
    s.bias[:] = np.arange(7)
    s.tau_payload[:] = 0.5
    tau = c(1, s)
    K, D = np.array(c.params.stiffness), np.array(c.params.damping)
    np.testing.assert_allclose(tau, K * (q_t[1] - 0.1) - D * 0.2 + np.arange(7) + 0.5)
    # at the target and at rest only gravity and payload remain
    s.q[:] = q_t[1]
    s.qd[:] = 0
    np.testing.assert_allclose(c(1, s), np.arange(7) + 0.5)


def test_velocity_feedforward():
    c = JointImpedance(
        JointImpedanceParams(
            **with_robot_gains({"velocity_feedforward": True, "stiffness": None, "damping": None}, load_robot())
        )
    )
    qd_t = np.full((2, 7), 0.3)
    c.reset(ControlReference(dt=1e-3, q_t=np.zeros((2, 7)), qd_t=qd_t))
    s = ControlState()
    s.qd[:] = 0.3
    np.testing.assert_allclose(c(0, s), 0.0, atol=1e-12)


def test_params_validated():
    with pytest.raises(ConfigError, match="controller.stiffness.*7 joints"):
        with_robot_gains({"name": "joint_impedance", "stiffness": [1.0, 2.0]}, load_robot())
    with pytest.raises(ConfigError, match="stiffness"):
        registry.build("controller", {"name": "joint_impedance", "stiffness": [1.0, -2.0]})
    with pytest.raises(ConfigError, match="stifness"):
        registry.build("controller", {"name": "joint_impedance", "stifness": [1.0] * 7})
    with pytest.raises(ConfigError, match="effort_limits"):
        with_robot_gains({"name": "joint_impedance", "effort_limits": [39.0] * 6}, load_robot())
    # the robot's nominal gains fill a null
    g = with_robot_gains({"name": "joint_impedance", "stiffness": None, "damping": [3.0]}, load_robot())
    assert g["stiffness"] == load_robot().stiffness.tolist() and g["damping"] == [3.0] * 7


def test_cartesian_impedance_pulls_towards_the_target_and_keeps_the_null_space_out_of_the_task():
    rng = np.random.default_rng(0)
    J = rng.normal(size=(6, 7))
    T = np.eye(4)
    T_t = np.eye(4)
    T_t[:3, 3] = [0.01, 0.0, 0.0]
    c = registry.build(
        "controller", with_robot_gains({"name": "cartesian_impedance", "rot_stiffness": 0.0}, load_robot())
    )
    c.reset(ControlReference(dt=1e-3, q_t=np.ones((1, 7)), qd_t=np.zeros((1, 7)), T_S_E=T_t[None]))
    s = ControlState(tool=lambda: (T, J))
    tau = c(0, s)
    F = c.wrench(T_t, T, J, np.zeros(7))
    np.testing.assert_allclose(F, [c.params.pos_stiffness * 0.01, 0, 0, 0, 0, 0])
    # the null-space part produces no task-space force: J^+T (tau - J^T F) = 0
    Jpinv = np.linalg.pinv(J)
    np.testing.assert_allclose(Jpinv.T @ (tau - J.T @ F), 0.0, atol=1e-4)  # damped inverse
    assert np.abs(tau - J.T @ F).max() > 1e-3  # ... but it is there


def test_cartesian_needs_targets():
    c = registry.build("controller", with_robot_gains({"name": "cartesian_impedance"}, load_robot()))
    with pytest.raises(ValueError, match="T_S_E"):
        c.reset(ControlReference(dt=1e-3, q_t=np.zeros((1, 7)), qd_t=np.zeros((1, 7))))


def test_one_number_sets_every_joint_from_the_command_line():
    """``lfd controller.stiffness=200`` (the README's example) means 200 on each of the robot's joints."""
    from lfd.composition import compose_checked

    cfg = compose_checked(["controller.stiffness=200", "controller.damping=[1,1,1,1,2,2,2]"])
    robot = load_robot(cfg.robot)
    g = with_robot_gains(cfg.controller.model_dump(), robot)
    assert g["stiffness"] == [200.0] * 7
    assert g["damping"] == [1.0] * 4 + [2.0] * 3
    cfg = compose_checked(["controller=cartesian_impedance", "controller.null_stiffness=5"])
    g = with_robot_gains(cfg.controller.model_dump(), robot)
    assert g["null_stiffness"] == [5.0] * 7 and g["null_damping"] == [2.0] * 4 + [0.5] * 3  # the Gen3's own


@pytest.mark.parametrize("name", ["cartesian_impedance", "variable_impedance"])
def test_a_six_joint_arm_takes_the_cartesian_controllers_as_they_come(name):
    """``lfd robot=ur5e controller=cartesian_impedance``: the null-space gains are the robot's (6 values, no
    override), and on a square Jacobian the null-space posture term vanishes."""
    from lfd.composition import compose_checked

    cfg = compose_checked(["robot=ur5e", f"controller={name}"])
    robot = load_robot(cfg.robot)
    g = with_robot_gains(cfg.controller.model_dump(), robot)
    assert g["null_damping"] == (robot.impedance_damping / 10).tolist() and len(g["null_stiffness"]) == 6
    c = registry.build("controller", g)
    J = np.random.default_rng(1).normal(size=(6, 6))
    s = ControlState(6)
    s.q[:] = 0.3
    s.qd[:] = -0.2
    tau_n = c.null.Kn * (0 - s.q) - c.null.Dn * s.qd  # the posture torque before the projection
    assert np.abs(c.null(0, J, np.zeros(6), s)).max() < 1e-3 * np.abs(tau_n).max()  # left: the 1e-6 damping
    with pytest.raises(ConfigError, match="controller.null_damping=null"):
        registry.build("controller", {"name": name})  # no robot filled it in


@pytest.mark.parametrize("robot", ["gen3", "panda", "ur5e"])
def test_tool_point_gains_are_bounded_by_the_torque_they_ask_at_home(robot):
    """A Cartesian gain is refused when a 1 mm (1 mrad) tool error at the home posture asks a joint for more
    than its torque limit, through the model's own Jacobian (equal to pytorch-kinematics' to 1e-12); the
    built-in gains are well inside, and a gain just above the bound is refused naming key, joint and bound."""
    from lfd.composition import compose_checked
    from lfd.control.gain_bounds import home_jacobian

    r = load_robot({"name": robot})
    J = home_jacobian(r)
    assert np.abs(J - r.jacobian(r.home)[0].numpy()).max() < 1e-12
    bound = (r.tau_max / (1e-3 * np.linalg.norm(J[:3], axis=0))).min()  # N/m
    for name in ("cartesian_impedance", "variable_impedance"):
        compose_checked([f"robot={robot}", f"controller={name}"])  # the defaults fit
    compose_checked([f"robot={robot}", "controller=cartesian_impedance", f"controller.pos_stiffness={0.99 * bound}"])
    with pytest.raises(ConfigError) as e:
        compose_checked(
            [f"robot={robot}", "controller=cartesian_impedance", f"controller.pos_stiffness={1.01 * bound}"]
        )
    msg = str(e.value)
    assert "pos_stiffness=" in msg and f"expected at most {bound:g} N/m" in msg and "home posture" in msg
    assert "\n" not in msg
    with pytest.raises(ConfigError, match=r"damping_ratio x sqrt\(rot_stiffness_max x apparent_inertia\)"):
        compose_checked([f"robot={robot}", "controller=variable_impedance", "controller.apparent_inertia=1e9"])
