"""The simulated robot's errors beyond the calibration's model: link lengths, elastic joints, encoder
noise; and that every calibration arm faces the same robot."""

import numpy as np
import pytest

from lfd.kinematics.robot import RobotModel, robot_config
from lfd.sim.own_model import OwnModel
from lfd.sim.pool import run_trials
from lfd.sim.robot import chain_links
from lfd.sim.trial_setup import build_model
from lfd.sim.true_arm import TrueArm, draw_sim_robot
from lfd.types import Calibration
from lfd.world.ft_sensor import FTSensorConfig
from lfd.world.robot_error import IDEAL_DYNAMICS, RobotError
from lfd.world.scene import T_W_R
from lfd.world.task import TaskConfig
from tests.sim.test_replay_trials import make_plan

TASK = TaskConfig()
EXACT = dict(
    joint_offset_sigma_deg=0.0,
    base_pos_sigma_mm=0.0,
    base_rot_sigma_deg=0.0,
    link_sigma_mm=0.0,
    friction_rel=0.0,
    **IDEAL_DYNAMICS,
)


def _Rx(a):
    c, s = np.cos(a), np.sin(a)
    return np.array([[1, 0, 0], [0, c, -s], [0, s, c]])


def test_a_link_length_error_moves_the_tool_by_that_vector():
    gm = RobotModel()
    T_nom = np.eye(4)
    T_nom[:3, 3] = [-0.4, 0.1, -0.05]
    nominal = draw_sim_robot(RobotError(**EXACT), T_nom)
    n = len(chain_links(gm))
    assert nominal.link_dp.shape == (n, 3) and not nominal.link_dp.any()
    q = gm.home + np.random.default_rng(0).uniform(-0.5, 0.5, (4, 7))
    p0 = TrueArm(nominal, None, TASK).tool_in_R(q)
    # the shoulder's origin 1 mm up along the base z: the whole arm, tool included, 1 mm up in {R}
    dp = np.zeros((n, 3))
    dp[0] = [0.0, 0.0, 1e-3]
    nominal.link_dp = dp
    p1 = TrueArm(nominal, None, TASK).tool_in_R(q)
    np.testing.assert_allclose(p1[:, :3, 3] - p0[:, :3, 3], np.tile([0, 0, 1e-3], (4, 1)), atol=1e-12)
    np.testing.assert_allclose(p1[:, :3, :3], p0[:, :3, :3], atol=1e-12)
    # the flange 0.5 mm off along the bracelet's x: the tool moves by R_R_bracelet (0.5 mm, 0, 0);
    # the bracelet frame is {E} turned back by the flange joint's rpy (pi, 0, 0)
    dp = np.zeros((n, 3))
    dp[-1] = [0.5e-3, 0.0, 0.0]
    nominal.link_dp = dp
    p2 = TrueArm(nominal, None, TASK).tool_in_R(q)
    R_bracelet = p0[:, :3, :3] @ _Rx(np.pi).T
    np.testing.assert_allclose(p2[:, :3, 3] - p0[:, :3, 3], R_bracelet @ [0.5e-3, 0, 0], atol=1e-12)


def test_only_the_simulated_robot_has_the_link_errors():
    # the replay's model carries them; the controller's own model (OwnModel) stays nominal
    import mujoco

    from lfd.sim.robot import RobotIndex
    from lfd.testing.replay import scripted_task

    placement, _ = scripted_task(TASK, robot_config(), time_scale=0.5, rate=50.0)
    plan = make_plan(placement)
    plan.truth = draw_sim_robot(RobotError(link_sigma_mm=1.0), placement.T_R_S)
    m = build_model(plan)
    d = mujoco.MjData(m)
    idx = RobotIndex.of(m, TASK)
    q = placement.q[len(placement.q) // 2]
    d.qpos[idx.qpos] = q
    mujoco.mj_kinematics(m, d)
    p_sim = np.linalg.inv(plan.T_W_S_true) @ np.r_[d.site_xpos[idx.tool_site], 1.0]
    shadow = OwnModel(plan.robot)
    shadow.q[:] = q
    T_ctrl, _ = shadow()
    T_nom = RobotModel().fk(q[None]).numpy()[0]
    np.testing.assert_allclose(T_ctrl, T_nom, atol=1e-12)
    off = np.linalg.norm(p_sim[:3] - T_nom[:3, 3])
    assert 0.5e-3 < off < 10e-3  # 8 origins of 1 mm sigma each: millimetres at the tool


def test_elastic_joints_sag_by_tau_over_k():
    from lfd.testing.replay import scripted_task

    placement, _ = scripted_task(TASK, robot_config(), time_scale=0.5, rate=50.0)
    rigid = make_plan(placement)
    elastic = make_plan(placement)
    # soft, so the sag stands out of the friction's ~0.5 mrad (and not so soft that the velocity estimate's
    # loop through tau/k rings: a D / (k dt) of 0.7 at the 25 Hz filter; lfd.control.estimation)
    elastic.truth = draw_sim_robot(RobotError(**{**EXACT, "joint_stiffness_Nm_rad": (4000.0, 4000.0)}), placement.T_R_S)
    (a,) = run_trials(rigid, np.zeros((1, 3)), workers=1)
    (b,) = run_trials(elastic, np.zeros((1, 3)), workers=1)
    assert a.success and b.success
    # at rest the encoders (motor side) reach the target; the links lag by tau/k under gravity
    sag = b.q[-1] - a.q[-1]
    expected = -b.tau[-1] / 4000.0
    assert np.abs(expected[1]) > 2e-3  # the shoulder carries the arm: ~12 N m
    assert b.interventions == 0
    np.testing.assert_allclose(sag, expected, atol=3e-4)


def test_encoders_read_offsets_sag_and_noise():
    T = np.eye(4)
    truth = draw_sim_robot(RobotError(seed=3, encoder_noise_deg=0.01), T)
    arm = TrueArm(truth, None, TASK)
    q = np.tile(RobotModel().home, (400, 1))
    tau = arm.load_torques(q[:1])[0]
    exact = arm.encoders(q[:1], None)[0]
    res = truth.encoder_resolution
    assert res == pytest.approx(np.deg2rad(0.001))  # the default quantisation step
    np.testing.assert_allclose(exact, q[0] - truth.dq + tau / truth.stiffness, atol=res / 2 + 1e-15)
    np.testing.assert_allclose(exact / res, np.round(exact / res), atol=1e-6)  # whole counts
    assert np.abs(tau[1]) > 1.0  # gravity on the shoulder
    noisy = arm.encoders(q, np.random.default_rng(0))
    assert np.std(noisy - exact, axis=0) == pytest.approx(np.full(7, np.deg2rad(0.01)), rel=0.15)


def test_every_calibration_arm_faces_the_same_robot():
    # prepare_plan draws the simulated robot from robot_error alone: the method changes only the estimates
    from types import SimpleNamespace

    from lfd import registry
    from lfd.sim.config import ReplayConfig
    from lfd.stages.replay_plan import prepare_plan
    from lfd.testing.replay import scripted_task

    placement, _ = scripted_task(TASK, robot_config(), time_scale=0.5, rate=50.0)
    cfg = SimpleNamespace(
        task=TASK,
        robot=robot_config(),
        replay=ReplayConfig(),
        robot_error=RobotError(seed=4),
        controller=registry.validate_section("controller", {"name": "joint_impedance"}),
        adaptation=registry.validate_section("adaptation", {"name": "none"}),
        ft_sensor=FTSensorConfig(),
        plugin_dirs=[],
    )
    truth = draw_sim_robot(cfg.robot_error, placement.T_R_S)
    arm = TrueArm(truth, None, TASK)
    plans = []
    for name in ("none", "joint_offsets"):
        cal, _ = registry.build("calibration", {"name": name})(
            RobotModel(), placement.q, placement.T_R_S, arm, np.random.default_rng(0)
        )
        assert isinstance(cal, Calibration)
        plans.append(prepare_plan(cfg, placement, cal, seed=5)[0])
    a, b = plans
    for key in ("dq_true", "T_W_S_true"):
        np.testing.assert_array_equal(getattr(a, key), getattr(b, key))
    for key in ("link_dp", "stiffness", "mass_scale", "com_dp", "friction_scale"):
        np.testing.assert_array_equal(getattr(a.truth, key), getattr(b.truth, key))
    assert a.truth.encoder_noise == b.truth.encoder_noise > 0 and a.seed == b.seed
    assert a.truth.payload_scale == b.truth.payload_scale != 1.0
    np.testing.assert_allclose(a.T_W_S_true, T_W_R(TASK) @ truth.T_R_S)
    assert not np.array_equal(a.dq_est, b.dq_est)  # what differs: the estimates
