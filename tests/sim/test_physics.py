"""The replay's physical world: arm collision, joint friction, the gripper command, per-trial draws."""

import mujoco
import numpy as np
import pytest

from lfd.kinematics.robot import RobotModel, robot_config
from lfd.sim.config import Randomise, ReplayConfig
from lfd.sim.contacts import CLASSES, PenetrationTracker, geom_classes
from lfd.sim.gripper_command import grasp_state, gripper_schedule
from lfd.sim.plan import ReplayPlan
from lfd.sim.pool import run_trials
from lfd.sim.robot import RobotIndex, add_robot
from lfd.testing.replay import scripted_plan, scripted_task
from lfd.world.ft_sensor import FTSensorConfig
from lfd.world.scene import T_W_R, build_scene
from lfd.world.task import TaskConfig

TASK = TaskConfig()
ROBOT = robot_config()


def _scene(T_R_S):
    spec = build_scene(TASK)
    add_robot(spec, TASK, T_W_R(TASK) @ T_R_S)
    m = spec.compile()
    return m, mujoco.MjData(m), RobotIndex.of(m, TASK)


def _arm_contacts(m, d, idx):
    cls = geom_classes(m, idx.gripper_geoms)
    arm = CLASSES.index("arm")
    return [
        (CLASSES[cls[c.geom1]], CLASSES[cls[c.geom2]], -c.dist)
        for c in (d.contact[i] for i in range(d.ncon))
        if arm in (cls[c.geom1], cls[c.geom2])
    ]


def test_arm_links_collide_with_the_table_but_not_with_each_other():
    T_R_S = np.eye(4)
    T_R_S[:3, 3] = [-0.1, -0.45, TASK.table_height - TASK.p_W_R[2]]
    m, d, idx = _scene(T_R_S)
    home = RobotModel(ROBOT).home
    d.qpos[idx.qpos] = home
    mujoco.mj_forward(m, d)
    assert _arm_contacts(m, d, idx) == [], "at home the arm touches nothing (no link-link, link-gripper contacts)"
    # turn towards the table and fold the arm down through it: the forearm and wrist now hit it
    q = np.array(home)
    q[0], q[1], q[3] = -np.pi / 2, 2.0, 0.3
    d.qpos[idx.qpos] = q
    mujoco.mj_forward(m, d)
    hits = _arm_contacts(m, d, idx)
    assert hits and all(set(pair[:2]) == {"arm", "table"} for pair in hits)
    assert max(p[2] for p in hits) > 0.01


def test_joint_friction_armature_and_damping_are_on_every_arm_joint():
    m, _, idx = _scene(np.eye(4))
    dof = np.arange(idx.qvel.start, idx.qvel.stop)
    np.testing.assert_allclose(m.dof_frictionloss[dof], [0.2] * 4 + [0.1] * 3)
    np.testing.assert_allclose(m.dof_armature[dof], ROBOT.armature)
    np.testing.assert_allclose(m.dof_damping[dof], ROBOT.damping)


def _plan(d, replay=None):
    t = np.arange(len(d)) * 0.01
    return ReplayPlan(
        task=TASK,
        robot=ROBOT,
        replay=replay or ReplayConfig(),
        controller={"name": "joint_impedance"},
        plugin_dirs=[],
        T_W_S_true=np.eye(4),
        dq_true=np.zeros(7),
        dq_est=np.zeros(7),
        t=t,
        q_hat=np.zeros((len(d), 7)),
        qd_hat=np.zeros((len(d), 7)),
        d=np.asarray(d, float),
    )


def test_gripper_command_ignores_regression_overshoot_and_dips():
    ow, travel = TASK.gripper.open_width, (TASK.gripper.open_width - 0.01) / 2
    # open, close onto the box, hold, open: once clean, once as a GMR draws it (overshoot above the
    # opening, a dip below the box width, a wobble around the grasp threshold while holding)
    clean = np.r_[
        np.full(100, 0.080),
        np.linspace(0.080, 0.050, 50),
        np.full(200, 0.050),
        np.linspace(0.050, 0.080, 50),
        np.full(100, 0.080),
    ]
    gmr = clean.copy()
    gmr[:100] = 0.088
    gmr[150:350] = 0.050 + 0.004 * np.sin(np.linspace(0, 12 * np.pi, 200)) - 0.003  # 0.043 .. 0.051
    gmr[420:] = 0.088
    t = np.arange(0, len(clean) * 0.01, 0.001)
    c_clean, h_clean = gripper_schedule(_plan(clean), t, ow, travel)
    c_gmr, h_gmr = gripper_schedule(_plan(gmr), t, ow, travel)
    assert c_gmr.min() >= 0 and c_gmr.max() <= travel
    np.testing.assert_allclose(
        c_gmr[(t < 0.99) | (t > 4.6)], 0.0, atol=1e-12
    )  # the overshoot cannot open past the width
    held = (t > 2.2) & (t < 3.4)
    np.testing.assert_array_equal(c_gmr[held], c_clean[held])  # the dip and wobble do not reach the fingers
    np.testing.assert_allclose(c_gmr[held], travel, atol=1e-12)
    np.testing.assert_allclose(h_gmr[held], 1.0, atol=1e-12)
    # the closing command moves at the gripper's speed until the pads meet the box
    step = np.abs(np.diff(c_gmr))
    contact = (ow - TASK.box_size) / 2
    below = c_gmr[1:] < contact - 1e-9
    assert step[below].max() <= ReplayConfig().finger_speed * 0.001 + 1e-12


def test_grasp_hysteresis():
    d = np.array([0.08, 0.053, 0.055, 0.057, 0.059, 0.055, 0.06, 0.05])
    np.testing.assert_array_equal(grasp_state(d, 0.054, 0.058), [0, 1, 1, 1, 0, 0, 0, 1])
    with pytest.raises(ValueError, match="release_level"):
        ReplayConfig(grasp_level=0.6, release_level=0.5)


def test_grasp_fires_at_the_median_of_quick_closings():
    """The mean of step-like closings at different times crosses the half-way level at their median
    time; the command leads it by the fingers' half travel, so they are half closed then."""
    from lfd.sim.gripper_command import grasp_levels

    ow, box = TASK.gripper.open_width, TASK.box_size
    t = np.arange(0.0, 4.0, 0.001)
    closings = np.array([1.8, 2.0, 2.1, 2.3])  # each demonstration closes in 0.2 s at its own time
    d = np.mean([np.interp(t, [c - 0.1, c + 0.1], [ow, box]) for c in closings], axis=0)
    close_below, open_above = grasp_levels(box, ow, ReplayConfig())
    t_mid = t[np.flatnonzero(d < close_below)[0]]
    assert abs(t_mid - np.median(closings)) < 0.03
    old = t[np.flatnonzero(d < box + 0.004)[0]]  # a level near the box fires with the last closing
    assert old > closings.max()


@pytest.fixture(scope="module")
def scripted():
    return scripted_task(TASK, ROBOT, time_scale=0.5, rate=50.0)


def test_randomised_friction_and_softness_are_drawn_per_trial_from_its_seed(scripted):
    placement, _ = scripted
    rcfg = ReplayConfig(workers=1, settle_s=0.2, randomise=Randomise(friction_rel=0.2, softness_rel=0.2))

    def plan(seed):
        return scripted_plan(placement, TASK, ROBOT, rcfg, seed=seed)

    a = run_trials(plan(3), np.zeros((2, 3)), workers=1)
    b = run_trials(plan(3), np.zeros((2, 3)), workers=1)
    c = run_trials(plan(4), np.zeros((1, 3)), workers=1)
    assert a[0].randomised and a[0].randomised != a[1].randomised  # each trial its own draw
    assert [r.randomised for r in a] == [r.randomised for r in b]  # the same seed, the same draws
    np.testing.assert_array_equal(a[1].box_pose, b[1].box_pose)
    assert c[0].randomised != a[0].randomised
    lo, hi = a[0].randomised["friction_scale_range"]
    assert 0.3 < lo < 1 < hi < 3
    off = run_trials(
        plan(3).__class__(**{**plan(3).__dict__, "replay": ReplayConfig(workers=1, settle_s=0.2)}),
        np.zeros((1, 3)),
        workers=1,
    )
    assert off[0].randomised == {}


def test_an_ideal_sensor_is_exactly_the_tared_physics(scripted):
    placement, _ = scripted
    ideal = FTSensorConfig(
        filter_hz=0,
        noise_force=0,
        noise_torque=0,
        bias_force=0,
        bias_torque=0,
        drift_force_per_s=0,
        drift_torque_per_s=0,
        resolution_force=0,
        resolution_torque=0,
    )
    mk = lambda s: ReplayPlan(  # noqa: E731 (one plan per sensor model, inline)
        task=TASK,
        robot=ROBOT,
        replay=ReplayConfig(workers=1, settle_s=0.5),
        controller={"name": "joint_impedance"},
        plugin_dirs=[],
        T_W_S_true=T_W_R(TASK) @ placement.T_R_S,
        dq_true=np.zeros(7),
        dq_est=np.zeros(7),
        t=placement.t,
        q_hat=placement.q,
        qd_hat=placement.qd,
        d=placement.d,
        ft_sensor=s,
    )
    (r,) = run_trials(mk(ideal), np.zeros((1, 3)), workers=1)
    np.testing.assert_allclose(r.wrench[0], 0.0, atol=1e-9)
    (n,) = run_trials(mk(FTSensorConfig()), np.zeros((1, 3)), workers=1)
    np.testing.assert_array_equal(n.box_pose, r.box_pose)  # the sensor observes, it does not change the physics
    quiet = n.t < n.t[0] + 0.25
    noise = (n.wrench - r.wrench)[quiet, 2]
    assert 0.002 < noise.std() < 0.03  # 0.03 N white noise box-averaged over 10 samples: ~0.01 N


def test_penetration_tracker_takes_the_deepest_contact_per_pair():
    m, d, idx = _scene(np.eye(4))
    cls = geom_classes(m, idx.gripper_geoms)
    assert {CLASSES[c] for c in cls} >= {
        "table",
        "fixed",
        "held",
        "pad",
        "gripper",
        "arm",
    }  # bodies "receptacle", "box"
    track = PenetrationTracker(cls)
    box = m.body("box").id
    d.qpos[m.jnt_qposadr[m.joint("box_free").id] + 2] -= 0.0007  # sink the box 0.7 mm into the table
    mujoco.mj_forward(m, d)
    assert (
        box in m.geom_bodyid[[d.contact[i].geom1 for i in range(d.ncon)] + [d.contact[i].geom2 for i in range(d.ncon)]]
    )
    track.update(d)
    assert track.max_mm()["held-table"] == pytest.approx(0.7, abs=1e-6) and track.max_mm()["held-fixed"] == 0.0
