"""The task scene: geometry from TaskConfig, the F/T site {R}, the coupled gripper, the hand servos."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from lfd.world import hand_held
from lfd.world import scene as S
from lfd.world.task import TaskConfig


def _compile(task, hand=False):
    spec = S.build_scene(task)
    names = hand_held.add_hand(spec, task) if hand else None
    m = spec.compile()
    return m, mujoco.MjData(m), names


def test_physics_settings_are_the_ones_that_hold_a_tight_insertion():
    m, _, _ = _compile(TaskConfig())
    assert m.opt.timestep == pytest.approx(0.0005)  # one contact world: half the contacts' time constant
    assert m.opt.integrator == mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    assert m.opt.cone == mujoco.mjtCone.mjCONE_ELLIPTIC and m.opt.impratio == pytest.approx(10)
    rec = [g for g in range(m.ngeom) if m.geom(g).name.startswith("rec_")]
    assert all(m.geom_type[g] == mujoco.mjtGeom.mjGEOM_BOX for g in rec), "receptacle from box primitives"
    assert np.all(m.geom_margin[rec] == 0) and np.all(m.geom_condim[rec] == 4)
    assert np.allclose(m.geom_solref[rec], [0.001, 1]) and np.allclose(m.geom_solimp[rec, :3], [0.99, 0.999, 0.0005])


@pytest.mark.parametrize("clearance", [0.0005, 0.001, 0.002])
def test_hole_width_follows_clearance_and_site_R_is_the_inner_floor_centre(clearance):
    task = TaskConfig(clearance=clearance, p_W_R=(0.1, -0.2, 0.85), yaw_W_R=0.3)
    m, d, _ = _compile(task)
    mujoco.mj_forward(m, d)
    T = S.T_W_R(task)
    site = m.site("R").id
    assert np.allclose(d.site_xpos[site], task.p_W_R)
    assert np.allclose(d.site_xmat[site].reshape(3, 3), T[:3, :3])
    # inner face of the +x wall at box/2 + clearance in {R}
    g = m.geom("rec_wall_px").id
    p_R = T[:3, :3].T @ (d.geom_xpos[g] - T[:3, 3])
    assert p_R[0] - m.geom_size[g][0] == pytest.approx(task.box_size / 2 + clearance, abs=1e-9)
    # the floor's top face is z = 0 of {R}
    f = m.geom("rec_floor").id
    assert (T[:3, :3].T @ (d.geom_xpos[f] - T[:3, 3]))[2] + m.geom_size[f][2] == pytest.approx(0, abs=1e-9)


def test_lead_in_plate_spans_the_45_degree_bevel():
    task = TaskConfig()
    m, d, _ = _compile(task)
    mujoco.mj_forward(m, d)
    g = m.geom("rec_chamfer_px").id
    R = d.geom_xmat[g].reshape(3, 3)
    n = R[:, 2]  # top face normal: inward and up
    assert np.allclose(n, np.array([-1, 0, 1]) / np.sqrt(2), atol=1e-9)
    top = d.geom_xpos[g] + n * m.geom_size[g][2] - np.asarray(task.p_W_R)
    b, H, c = task.inner_half, task.wall_height, task.chamfer
    for pt in (np.array([b, 0, H - c]), np.array([b + c, 0, H])):  # both edges of the bevel on that plane
        assert abs(np.dot(pt - top, n)) < 1e-9
    assert m.geom_size[g][0] == pytest.approx(c * np.sqrt(2) / 2)


def test_ft_sensor_reads_support_reaction_and_the_seated_box_weight():
    task = TaskConfig()
    spec = S.build_scene(task)
    m = spec.compile()
    d = mujoco.MjData(m)
    mujoco.mj_forward(m, d)
    rest = d.sensordata[:6].copy()
    assert rest[:3] == pytest.approx([0, 0, task.receptacle_mass * S.GRAVITY], abs=1e-9)
    # put the box on the receptacle floor, slightly off-centre, and let it settle
    adr = m.jnt_qposadr[m.joint("box_free").id]
    d.qpos[adr : adr + 3] = np.asarray(task.p_W_R) + [0.0005, 0.0, 0.0001]
    d.qpos[adr + 3 : adr + 7] = [1, 0, 0, 0]
    for _ in range(300):
        mujoco.mj_step(m, d)
    w = -(d.sensordata[:6] - rest)  # the wrench the box puts on {R}
    assert w[:3] == pytest.approx([0, 0, -task.box_mass * S.GRAVITY], abs=2e-3)
    assert w[5] == pytest.approx(0, abs=1e-5)
    # the box's weight acts 0.5 mm off the origin along x: My = x * Fz... r x F with F = -mg z: My = +x m g
    assert w[4] == pytest.approx(0.0005 * task.box_mass * S.GRAVITY, abs=2e-5)


def test_coupled_fingers_move_together_and_close_on_the_box_width():
    task = TaskConfig()
    spec = S.build_scene(task)
    base = spec.worldbody.add_body(name="mount", pos=[0.0, 0.0, 1.2])
    names = hand_held.add_gripper(spec, base, task, quat=(0, 1, 0, 0))
    m = spec.compile()
    d = mujoco.MjData(m)
    j1, j2 = (m.jnt_qposadr[m.joint(j).id] for j in names.finger_joints)
    d.ctrl[m.actuator(names.grip_actuator).id] = 0.02
    for _ in range(1500):
        mujoco.mj_step(m, d)
    assert d.qpos[j1] == pytest.approx(0.02, abs=2e-4) and d.qpos[j2] == pytest.approx(d.qpos[j1], abs=1e-4)
    # {G} sits between the pads: the pads' inner faces are at +-d_G/2 along x of {G}
    G = m.site(names.site).id
    R_WG = d.site_xmat[G].reshape(3, 3)
    d_G = task.gripper.open_width - d.qpos[j1] - d.qpos[j2]
    for k, sign in ((1, 1), (2, -1)):
        pad = m.geom(f"gripper_pad{k}").id
        x_G = (R_WG.T @ (d.geom_xpos[pad] - d.site_xpos[G]))[0]
        assert sign * x_G - task.gripper.pad_thickness / 2 == pytest.approx(d_G / 2, abs=1e-6)


def test_hand_ctrl_and_hand_pose_are_inverse_and_match_the_model():
    task = TaskConfig()
    m, d, names = _compile(task, hand=True)
    rng = np.random.default_rng(0)
    q6 = np.concatenate([rng.normal(0, 0.05, 3), rng.normal(0, 0.3, 3)])
    adr = [m.jnt_qposadr[m.joint(j).id] for j in names.joints]
    d.qpos[adr] = q6
    mujoco.mj_forward(m, d)
    G = m.site(names.gripper.site).id
    T = hand_held.hand_pose(q6, names.p0)
    assert np.allclose(T[:3, 3], d.site_xpos[G], atol=1e-12)
    assert np.allclose(T[:3, :3], d.site_xmat[G].reshape(3, 3), atol=1e-12)
    assert np.allclose(hand_held.hand_ctrl(T, names.p0), q6, atol=1e-12)
    # at zero the gripper points straight down: R_W_G = diag(1, -1, -1)
    assert np.allclose(hand_held.hand_pose(np.zeros(6), names.p0)[:3, :3], np.diag([1.0, -1, -1]))


def test_marker_sites_follow_the_layout():
    from lfd.world.markers import MarkersConfig

    task = TaskConfig()
    mk = MarkersConfig(
        receptacle={"A": (0.07, 0.0, 0.04), "B": (0.0, 0.08, 0.03), "C": (-0.07, -0.05, 0.02)},
        gripper={"P": (0.03, 0.0, -0.1), "Q": (0.0, 0.03, -0.12), "S": (-0.03, 0.0, -0.15), "U": (0.0, -0.02, -0.19)},
        fingers=("FA", "FB"),
    )
    spec = S.build_scene(task, mk)
    hand_held.add_hand(spec, task, mk)
    m = spec.compile()
    d = mujoco.MjData(m)
    mujoco.mj_forward(m, d)
    for name, p in mk.receptacle.items():
        assert np.allclose(d.site_xpos[m.site(f"marker_{name}").id], np.asarray(task.p_W_R) + p)
    G = m.site("gripper_G").id
    for name, p in mk.gripper.items():
        x = d.site_xmat[G].reshape(3, 3).T @ (d.site_xpos[m.site(f"marker_{name}").id] - d.site_xpos[G])
        assert np.allclose(x, p, atol=1e-12)
    fa, fb = (d.site_xpos[m.site(f"marker_{n}").id] for n in ("FA", "FB"))
    assert np.linalg.norm(fa - fb) - mk.finger_marker_offset == pytest.approx(task.gripper.open_width)


@pytest.mark.parametrize(
    "bad", [{"clearance": -0.001}, {"wall_height": 0.06}, {"grasp_height": 0.03}, {"chamfer": 0.01}, {"box_size": 0.09}]
)
def test_impossible_task_geometry_is_refused(bad):
    from pydantic import ValidationError

    with pytest.raises(ValidationError):
        TaskConfig(**bad)
