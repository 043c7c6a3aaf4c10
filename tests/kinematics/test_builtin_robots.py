"""The built-in Panda and UR5e against their manufacturers' DH tables and Pinocchio; every built-in's asset
is its module's text; the MuJoCo replay arm compiles from the same URDF."""

import importlib

import numpy as np
import pytest

from lfd.kinematics.robot import load_robot

BUILTINS = ("gen3", "panda", "ur5e")


def _rz(q):
    c, s = np.cos(q), np.sin(q)
    T = np.eye(4)
    T[:2, :2] = [[c, -s], [s, c]]
    return T


def _rx(a):
    c, s = np.cos(a), np.sin(a)
    T = np.eye(4)
    T[1:3, 1:3] = [[c, -s], [s, c]]
    return T


def _t(x, y, z):
    T = np.eye(4)
    T[:3, 3] = (x, y, z)
    return T


def panda_dh_flange(q):
    """Franka's modified (Craig) DH: T_{i-1,i} = Rx(alpha_{i-1}) Tx(a_{i-1}) Rz(q_i) Tz(d_i), then the flange."""
    from lfd.kinematics.robots.panda import DH

    T = np.eye(4)
    for (a, d, alpha), qi in zip(DH, list(q) + [0.0], strict=True):
        T = T @ _rx(alpha) @ _t(a, 0, 0) @ _rz(qi) @ _t(0, 0, d)
    return T


def ur5e_dh_frames(q):
    """UR's standard DH: T_{i-1,i} = Rz(q_i) Tz(d_i) Tx(a_i) Rx(alpha_i); the frames 1..6."""
    from lfd.kinematics.robots.ur5e import DH

    T, out = np.eye(4), []
    for (d, a, alpha), qi in zip(DH, q, strict=True):
        T = T @ _rz(qi) @ _t(0, 0, d) @ _t(a, 0, 0) @ _rx(alpha)
        out.append(T)
    return out


def _q(robot, n, seed):
    rng = np.random.default_rng(seed)
    return rng.uniform(np.maximum(robot.q_lower, -np.pi), np.minimum(robot.q_upper, np.pi), (n, robot.n))


@pytest.mark.parametrize("name", BUILTINS)
def test_asset_is_the_modules_text(name):
    mod = importlib.import_module(f"lfd.kinematics.robots.{name}")
    assert mod.ASSET.read_text() == mod.urdf_text(), f"assets/{name}.urdf is stale: python -m {mod.__name__}"


@pytest.mark.parametrize(
    "name, dh", [("panda", lambda q: panda_dh_flange(q)), ("ur5e", lambda q: ur5e_dh_frames(q)[-1])]
)
def test_flange_equals_the_published_dh_table(name, dh):
    robot = load_robot({"name": name, "tool_xyz": (0, 0, 0), "tool_rpy": (0, 0, 0)})
    q = _q(robot, 16, seed=3)
    T = robot.fk(q).numpy()
    for b in range(len(q)):
        np.testing.assert_allclose(T[b], dh(q[b]), atol=1e-12)


def test_published_limits():
    p, u = load_robot({"name": "panda"}), load_robot({"name": "ur5e"})
    np.testing.assert_allclose(p.q_lower, [-2.8973, -1.7628, -2.8973, -3.0718, -2.8973, -0.0175, -2.8973])
    np.testing.assert_allclose(p.q_upper, [2.8973, 1.7628, 2.8973, -0.0698, 2.8973, 3.7525, 2.8973])
    np.testing.assert_allclose(p.tau_max, [87] * 4 + [12] * 3)
    np.testing.assert_allclose(p.qd_max, [2.175] * 4 + [2.61] * 3)
    np.testing.assert_allclose(p.qdd_max, [15, 7.5, 10, 12.5, 15, 20, 20])  # Franka's datasheet
    assert u.qdd_max is None  # UR publishes none: the export checks velocities only
    np.testing.assert_allclose(u.tau_max, [150] * 3 + [28] * 3)
    np.testing.assert_allclose(u.qd_max, np.pi)
    assert u.n == 6 and u.export_joint_names[0] == "shoulder_pan_joint" and p.export_joint_names[6] == "panda_joint7"
    assert u.cfg.export_controller == "scaled_joint_trajectory_controller"
    for r in (p, u):  # home: inside the limits, the tool straight down (the tasks grasp from above)
        np.testing.assert_allclose(r.fk(r.home).numpy()[0][:3, 2], [0, 0, -1], atol=1e-9)


@pytest.mark.parametrize("name", BUILTINS)
def test_fk_and_jacobians_equal_pinocchio(name):
    pin = pytest.importorskip("pinocchio")
    robot = load_robot({"name": name})
    model = pin.buildModelFromUrdf(str(robot.urdf_path))
    data = model.createData()
    fid = model.getFrameId("tool_frame")
    q = _q(robot, 12, seed=5)
    T, J = (x.numpy() for x in robot.fk_jacobian(q))
    for b in range(len(q)):
        qp = pin.neutral(model)
        for jid in range(1, model.njoints):
            j = model.joints[jid]
            qp[j.idx_q : j.idx_q + j.nq] = (
                (np.cos(q[b, jid - 1]), np.sin(q[b, jid - 1])) if j.nq == 2 else q[b, jid - 1]
            )
        pin.framesForwardKinematics(model, data, qp)
        np.testing.assert_allclose(T[b], data.oMf[fid].homogeneous, atol=1e-9)
        Jp = pin.computeFrameJacobian(model, data, qp, fid, pin.LOCAL_WORLD_ALIGNED)
        np.testing.assert_allclose(J[b], Jp, atol=1e-9)


def test_ur5e_inertials_sit_at_urs_centres_of_mass():
    """Each link's CoM in the URDF, moved by the chain, lands where UR's DH frame i puts its published CoM."""
    pin = pytest.importorskip("pinocchio")
    from lfd.kinematics.robots.ur5e import COM, MASS

    robot = load_robot({"name": "ur5e"})
    model = pin.buildModelFromUrdf(str(robot.urdf_path))
    data = model.createData()
    q = _q(robot, 1, seed=7)[0]
    pin.forwardKinematics(model, data, q)
    frames = ur5e_dh_frames(q)
    for i in range(6):
        jid = model.getJointId(robot.joint_names[i])
        c_world = data.oMi[jid].act(model.inertias[jid].lever)
        np.testing.assert_allclose(c_world, (frames[i] @ np.r_[COM[i], 1.0])[:3], atol=1e-12)
        assert model.inertias[jid].mass == pytest.approx(MASS[i])


@pytest.mark.parametrize("name", BUILTINS)
def test_the_replay_arm_compiles_from_the_same_urdf(name):
    from lfd.sim.robot import robot_spec

    robot = load_robot({"name": name})
    m = robot_spec(robot.cfg).compile()
    assert m.nq == m.nu == robot.n
    np.testing.assert_allclose(m.actuator_ctrlrange[:, 1], robot.tau_max)
    np.testing.assert_allclose(m.dof_frictionloss, robot.frictionloss)
    assert m.body_mass.sum() > 5.0


@pytest.mark.parametrize("name", BUILTINS)
def test_joint_inertias_equal_pinocchios_mass_matrix(name):
    """The nominal gains' joint inertias (lfd.kinematics.joint_gains) are the diagonal of Pinocchio's CRBA."""
    pin = pytest.importorskip("pinocchio")
    from lfd.kinematics import urdf as U
    from lfd.kinematics.joint_gains import joint_inertia

    robot = load_robot({"name": name})
    model = pin.buildModelFromUrdf(str(robot.urdf_path))
    data = model.createData()
    inertials = U.link_inertials(robot.urdf_text)
    for q in _q(robot, 3, seed=11):
        qp = np.concatenate([[np.cos(v), np.sin(v)] if c else [v] for v, c in zip(q, robot.continuous, strict=True)])
        M = np.diag(pin.crba(model, data, qp))
        np.testing.assert_allclose(joint_inertia(robot.chain_joints, inertials, q, armature=0.1), M + 0.1, atol=1e-12)


def test_nominal_gains_come_from_the_joint_inertia_at_home():
    """robot=ur5e: K = M_ii omega^2, D = 2 zeta omega M_ii capped (the shoulder is), a stiffness of one's own
    gets the same damping ratio on it; the Cartesian null-space damping is a tenth of D."""
    from lfd.kinematics import joint_gains as G
    from lfd.kinematics import urdf as U

    r = load_robot({"name": "ur5e"})
    M = G.joint_inertia(r.chain_joints, U.link_inertials(r.urdf_text), r.home, armature=r.cfg.armature)
    np.testing.assert_allclose(r.stiffness, M * G.OMEGA**2)
    np.testing.assert_allclose(r.impedance_damping, np.minimum(2 * G.ZETA * G.OMEGA * M, G.D_MAX))
    assert r.impedance_damping[1] == G.D_MAX and r.impedance_damping[5] < G.D_MAX
    np.testing.assert_allclose(r.null_damping, r.impedance_damping / 10)
    own = load_robot({"name": "ur5e", "stiffness": 100.0})
    np.testing.assert_allclose(own.impedance_damping, np.minimum(2 * G.ZETA * np.sqrt(100.0 * M), G.D_MAX))
