"""URDF and the pytorch-kinematics path against independent implementations (Pinocchio, yourdfpy)."""

import numpy as np
import pytest
import torch

from tests.kinematics.conftest import pin_q, random_q


def test_asset_is_generated_text():
    from lfd.kinematics.robots.gen3 import ASSET
    from lfd.kinematics.robots.gen3 import urdf_text as gen3_urdf

    assert ASSET.read_text() == gen3_urdf(), "assets/gen3.urdf is stale: python -m lfd.kinematics.robots.gen3"


def test_urdf_validates_with_yourdfpy_and_has_limits():
    import yourdfpy

    from lfd.kinematics.robots.gen3 import ASSET

    u = yourdfpy.URDF.load(str(ASSET), load_meshes=False)
    assert u.validate()
    assert u.actuated_joint_names == [f"joint_{i}" for i in range(1, 8)]
    for j in u.joint_map.values():
        if j.type == "fixed":
            continue
        assert j.limit.effort in (39.0, 9.0) and j.limit.velocity in (1.3963, 1.2218)
        assert j.limit.lower < 0 < j.limit.upper
    # every link of the arm has an inertial and a collision primitive
    for ln in ["base_link", "shoulder_link", "forearm_link", "bracelet_link"]:
        link = u.link_map[ln]
        assert link.inertial.mass > 0
        assert link.collisions[0].geometry.cylinder is not None
    assert "tool_frame" in u.link_map


def test_published_flange_position_at_zero(robot):
    # reference: end_effector_link at (0, -0.02486, 1.18738) in base_link at q = 0 (rounded pi there)
    import yourdfpy

    u = yourdfpy.URDF.load(str(robot.urdf_path), load_meshes=False)
    u.update_cfg(np.zeros(7))
    T = u.get_transform("end_effector_link", "base_link")
    np.testing.assert_allclose(T[:3, 3], [0, -0.02486, 1.18738], atol=2e-5)
    T_S_E = robot.fk(np.zeros(7)).numpy()[0]
    np.testing.assert_allclose(T_S_E[:3, 3], T[:3, 3] + [0, 0, 0.12], atol=1e-12)


def test_limits_and_continuous_joints(robot):
    from lfd.kinematics.robot import load_robot

    np.testing.assert_allclose(robot.q_upper[[0, 2, 4, 6]], 2 * np.pi)
    np.testing.assert_allclose(robot.q_upper[[1, 3, 5]], [2.24, 2.57, 2.09])
    np.testing.assert_allclose(robot.q_lower, -robot.q_upper)
    np.testing.assert_allclose(robot.qd_max, [1.3963] * 4 + [1.2218] * 3)
    np.testing.assert_allclose(robot.tau_max, [39] * 4 + [9] * 3)
    m = load_robot({"continuous_limit": 3.5, "velocity_scale": 0.5})
    np.testing.assert_allclose(m.q_upper[[0, 2, 4, 6]], 3.5)
    np.testing.assert_allclose(m.qd_max, robot.qd_max * 0.5)


def test_fk_jacobian_match_pinocchio(robot, pin_model):
    import pinocchio as pin

    data = pin_model.createData()
    fid = pin_model.getFrameId("tool_frame")
    q = random_q(robot, 20, seed=1)
    T, J = robot.fk_jacobian(q)
    T2 = robot.fk(q)
    J2 = robot.jacobian(q)
    assert T.dtype == torch.float64 and T.shape == (20, 4, 4) and J.shape == (20, 6, 7)
    for b in range(len(q)):
        qp = pin_q(pin_model, q[b])
        pin.framesForwardKinematics(pin_model, data, qp)
        Tp = data.oMf[fid].homogeneous
        Jp = pin.computeFrameJacobian(pin_model, data, qp, fid, pin.LOCAL_WORLD_ALIGNED)
        np.testing.assert_allclose(T[b].numpy(), Tp, atol=1e-12)
        np.testing.assert_allclose(T2[b].numpy(), Tp, atol=1e-12)
        np.testing.assert_allclose(J[b].numpy(), Jp, atol=1e-12)
        np.testing.assert_allclose(J2[b].numpy(), Jp, atol=1e-12)


def test_configurable_tool_frame_matches_yourdfpy():
    import os
    import tempfile

    import yourdfpy

    from lfd.kinematics.robot import load_robot
    from lfd.kinematics.robots.gen3 import urdf_text as gen3_urdf

    xyz, rpy = (0.01, -0.02, 0.15), (0.1, -0.2, 0.3)
    m = load_robot({"tool_xyz": xyz, "tool_rpy": rpy})
    assert m.urdf_with_tool() == gen3_urdf(tool_xyz=xyz, tool_rpy=rpy)
    with tempfile.NamedTemporaryFile("w", suffix=".urdf", delete=False) as f:
        f.write(m.urdf_with_tool())
    try:
        u = yourdfpy.URDF.load(f.name, load_meshes=False)
        q = random_q(m, 5, seed=3)
        T = m.fk(q).numpy()
        for b in range(5):
            u.update_cfg(q[b])
            np.testing.assert_allclose(T[b], u.get_transform("tool_frame", "base_link"), atol=1e-12)
    finally:
        os.unlink(f.name)


def test_jacobian_finite_differences(robot):
    q = random_q(robot, 4, seed=2)
    J = robot.jacobian(q).numpy()
    eps = 1e-6
    for i in range(7):
        dq = np.zeros(7)
        dq[i] = eps
        Tp, Tm = robot.fk(q + dq).numpy(), robot.fk(q - dq).numpy()
        v = (Tp[:, :3, 3] - Tm[:, :3, 3]) / (2 * eps)
        dR = (Tp[:, :3, :3] - Tm[:, :3, :3]) / (2 * eps)
        W = dR @ np.swapaxes(robot.fk(q).numpy()[:, :3, :3], 1, 2)  # skew(w)
        w = np.stack([W[:, 2, 1], W[:, 0, 2], W[:, 1, 0]], axis=1)
        np.testing.assert_allclose(J[:, :3, i], v, atol=1e-8)
        np.testing.assert_allclose(J[:, 3:, i], w, atol=1e-8)


def test_bad_inputs_are_one_line_errors(tmp_path):
    from lfd.errors import ConfigError, InputError
    from lfd.kinematics.robot import load_robot

    with pytest.raises(ConfigError, match="robot.urdf"):
        load_robot({"urdf": str(tmp_path / "nope.urdf")})
    with pytest.raises(ConfigError, match="robot.velocity_scale"):
        load_robot({"velocity_scale": 0})
    bad = tmp_path / "bad.urdf"
    bad.write_text("<robot name='x'><link name='a'/></robot>")
    with pytest.raises(InputError, match="end_effector_link"):
        load_robot({"urdf": str(bad)})
    with pytest.raises(ConfigError, match="robot.home"):
        load_robot({"home": [0, 3.0, 0, 0, 0, 0, 0]})
