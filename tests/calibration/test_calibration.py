"""Calibration: base registration, joint-offset least squares, retargeting, methods and the stage."""

import numpy as np
import pytest

from lfd import registry
from lfd.calibration.core import fit_joint_offsets, register_points, retarget, tool_points
from lfd.calibration.methods import DEFAULT_TOOL_MARKERS, numpy_kinematics
from lfd.geometry import random_rotation, se3_exp, se3_from_Rp, se3_inv, so3_angle
from lfd.kinematics.robot import RobotModel
from lfd.stages.calibration import calibration_errors
from lfd.world.robot_error import IDEAL_DYNAMICS, RobotError, robot_truth


@pytest.fixture(scope="module")
def model():
    return RobotModel()


@pytest.fixture(scope="module")
def task_path(model):
    s = np.linspace(0, 1, 40)[:, None]
    return model.home + s * np.array([0.6, 0.3, -0.2, 0.4, 0.1, 0.3, -0.5])


def test_register_points_recovers_a_pose():
    rng = np.random.default_rng(1)
    T = se3_from_Rp(random_rotation(rng), rng.normal(size=3))
    P = rng.normal(size=(5, 3)) * 0.1
    X = P @ T[:3, :3].T + T[:3, 3]
    np.testing.assert_allclose(register_points(P, X), T, atol=1e-12)
    with pytest.raises(ValueError):
        register_points(P[:2], X[:2])


def test_offsets_recovered_exactly_without_noise(model, task_path):
    fk, jac = numpy_kinematics(model)
    rng = np.random.default_rng(2)
    dq_true = rng.normal(0, np.deg2rad(0.5), 7)
    T_true = se3_exp(np.r_[rng.normal(0, 2e-3, 3), rng.normal(0, 3e-3, 3)]) @ se3_from_Rp(np.eye(3), [-0.4, 0.1, -0.05])
    q_true = task_path[::2] + rng.uniform(-0.4, 0.4, (20, 7))
    P_E = np.array(list(DEFAULT_TOOL_MARKERS.values()))
    P_S = np.array(list(model.cfg.base_markers.values()))
    X_tool = tool_points(fk, q_true, P_E, T_true)
    X_base = P_S @ T_true[:3, :3].T + T_true[:3, 3]
    T0 = register_points(P_S, X_base)
    fit = fit_joint_offsets(fk, jac, q_true - dq_true, X_tool, P_E, T0, P_S, X_base)
    np.testing.assert_allclose(fit.dq, dq_true, atol=1e-8)
    np.testing.assert_allclose(fit.T_R_S, T_true, atol=1e-8)
    assert fit.rms_after_m < 1e-9 < fit.rms_before_m


def _arm(err: RobotError, T_nom):
    from lfd.sim.true_arm import TrueArm, draw_sim_robot
    from lfd.world.task import TaskConfig

    return TrueArm(draw_sim_robot(err, T_nom), None, TaskConfig())


RIGID_EXACT = dict(link_sigma_mm=0.0, **IDEAL_DYNAMICS)  # rigid, noiseless, continuous encoders


def test_noisy_markers_still_recover_the_offsets(model, task_path):
    # a robot with offsets and a base error only (what the fit models); the mocap adds 0.2 mm noise
    T_nom = se3_from_Rp(np.eye(3), [-0.4, 0.1, -0.05])
    m = registry.build("calibration", {"name": "joint_offsets"})
    for seed in range(3):
        arm = _arm(RobotError(seed=seed, **RIGID_EXACT), T_nom)
        cal, info = m(model, task_path, T_nom, arm, np.random.default_rng(seed))
        err = calibration_errors(cal, T_nom)
        # stated tolerance: 0.25 deg per joint (J1 is the weakest: it trades against the base yaw)
        assert err["dq_error_max_deg"] < 0.25 and err["dq_error_rms_deg"] < 0.12
        assert err["base_error_mm"] < 0.5 * err["base_error_nominal_mm"]
        # the residual is the marker noise, not the model: about 0.2 mm per coordinate
        assert 0.15 < info["residual_rms_mm_after"] < 0.25 < info["residual_rms_mm_before"]
    # noise-free markers: the fit is exact, so the tolerance above is the noise's doing
    exact = registry.build("calibration", {"name": "joint_offsets", "marker_noise_mm": 0.0})
    cal, _ = exact(model, task_path, T_nom, arm, np.random.default_rng(0))
    assert calibration_errors(cal, T_nom)["dq_error_max_deg"] < 1e-6


def test_joint_offsets_method_beats_nominal_on_a_robot_it_cannot_model(model, task_path):
    # link-length errors, elastic joints and encoder noise: the fit cannot reach the marker noise
    T_nom = se3_from_Rp(np.eye(3), [-0.4, 0.1, -0.05])
    arm = _arm(RobotError(seed=1), T_nom)
    cal, info = registry.build("calibration", {"name": "joint_offsets"})(
        model, task_path, T_nom, arm, np.random.default_rng(0)
    )
    _, rigid = registry.build("calibration", {"name": "joint_offsets"})(
        model, task_path, T_nom, _arm(RobotError(seed=1, **RIGID_EXACT), T_nom), np.random.default_rng(0)
    )
    assert info["residual_rms_mm_after"] > rigid["residual_rms_mm_after"] + 0.05
    # what matters: the tool on the task path (true robot vs what the controller believes)
    fk, _ = numpy_kinematics(model)
    q_m = arm.encoders(task_path, None)  # what the encoders read there at rest
    p_true = arm.tool_in_R(task_path)[:, :3, 3]
    p_cal = (cal.T_R_S @ fk(q_m + cal.dq))[:, :3, 3]
    p_nom = (T_nom @ fk(q_m))[:, :3, 3]
    e_cal = np.linalg.norm(p_cal - p_true, axis=1).max()
    e_nom = np.linalg.norm(p_nom - p_true, axis=1).max()
    assert e_cal < 1e-3 and e_nom > 5e-3


def test_none_method_is_nominal(model, task_path):
    T_nom = se3_from_Rp(np.eye(3), [-0.4, 0.1, -0.05])
    arm = _arm(RobotError(), T_nom)
    cal, _ = registry.build("calibration", {"name": "none"})(model, task_path, T_nom, arm, None)
    assert np.all(cal.dq == 0) and np.array_equal(cal.T_R_S, T_nom)
    np.testing.assert_array_equal(cal.dq_true, robot_truth(RobotError(), T_nom)[0])


def test_truth_is_seeded_and_scaled():
    T = np.eye(4)
    a, b = robot_truth(RobotError(seed=3), T), robot_truth(RobotError(seed=3), T)
    np.testing.assert_array_equal(a[0], b[0])
    z = robot_truth(RobotError(joint_offset_sigma_deg=0, base_pos_sigma_mm=0, base_rot_sigma_deg=0), T)
    assert np.all(z[0] == 0) and np.allclose(z[1], T)


def test_retarget_keeps_the_tool_path(model, task_path):
    fk, jac = numpy_kinematics(model)
    T_from = se3_from_Rp(np.eye(3), [-0.4, 0.1, -0.05])
    T_to = se3_exp(np.array([0.003, -0.002, 0.001, 0.002, -0.001, 0.004])) @ T_from
    q_new, err = retarget(fk, jac, task_path, T_from, T_to)
    assert err.max() < 1e-8
    A = T_from @ fk(task_path)
    B = T_to @ fk(q_new)
    np.testing.assert_allclose(B[:, :3, 3], A[:, :3, 3], atol=1e-9)
    assert so3_angle(se3_inv(A)[:, :3, :3] @ B[:, :3, :3]).max() < 1e-8


def test_stage(model, task_path, tmp_path):
    from types import SimpleNamespace

    from lfd.calibration.methods import JointOffsetsParams
    from lfd.stages.calibration import run_calibration
    from lfd.types import Calibration
    from tests.helpers import stage_context

    pl = SimpleNamespace(q=task_path, feasible=np.array([True]), T_R_S=se3_from_Rp(np.eye(3), [-0.4, 0.1, -0.05]))
    cal_cfg = registry.get("calibration", "joint_offsets").params(**JointOffsetsParams(n_poses=10).model_dump())
    from lfd.world.task import TaskConfig

    ctx = stage_context(tmp_path, robot=model.cfg, robot_error=RobotError(), calibration=cal_cfg, task=TaskConfig())
    res = run_calibration(ctx, {"placement": {"placement": pl}})
    cal = res.artefacts["calibration"]
    assert isinstance(cal, Calibration) and cal.method == "joint_offsets"
    for key in ("dq_est_deg", "dq_true_deg", "dq_error_deg", "base_error_mm", "base_error_nominal_mm"):
        assert key in res.summary
