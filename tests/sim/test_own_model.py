"""The controller knows only its own model: its bias is the nominal robot's, it reads no simulator state
but the encoders, the gripper's fingers and the F/T sensor, and the simulated robot differs from it
in what it cannot know (masses, centres of mass, payload, friction, actuators)."""

import dataclasses

import numpy as np
import pytest

from lfd.kinematics.robot import RobotModel, robot_config
from lfd.sim.pool import run_trials
from lfd.sim.robot import dynamic_bodies
from lfd.sim.true_arm import draw_sim_robot
from lfd.world.robot_error import RobotError
from lfd.world.task import TaskConfig
from tests.sim.test_replay_trials import make_plan

TASK = TaskConfig()


def _arm_model(truth=None):
    """Arm + gripper alone (no scene) at the origin, as compiled by the simulation."""
    import mujoco

    from lfd.sim.robot import RobotIndex, add_robot

    spec = mujoco.MjSpec()
    add_robot(spec, TASK, np.eye(4), None, truth=truth)
    m = spec.compile()
    return m, mujoco.MjData(m), RobotIndex.of(m, TASK)


def test_own_bias_is_mujocos_bias_of_the_nominal_robot():
    import mujoco

    from lfd.sim.own_model import OwnModel

    own = OwnModel(None, TASK)
    m, d, idx = _arm_model()
    rng = np.random.default_rng(0)
    out = np.zeros(7)
    for _ in range(5):
        q = RobotModel().home + rng.uniform(-0.8, 0.8, 7)
        qd = rng.uniform(-1, 1, 7)
        f = rng.uniform(0, 0.02, 2)
        d.qpos[idx.qpos], d.qvel[idx.qvel], d.qpos[idx.finger_qpos] = q, qd, f
        d.qvel[idx.qvel.stop :] = 0.0
        mujoco.mj_forward(m, d)
        own.q[:] = q
        own.bias(qd, f, out)
        np.testing.assert_allclose(out, d.qfrc_bias[idx.qvel], atol=1e-10)
        assert np.abs(out).max() > 1.0  # gravity on the shoulder: not a vacuous comparison


def _spec_with_robot(truth=None):
    import mujoco

    from lfd.sim.robot import add_robot

    spec = mujoco.MjSpec()
    add_robot(spec, TASK, np.eye(4), truth=truth)
    return spec


def test_the_drawn_robot_weighs_what_the_controller_does_not_know():
    import mujoco

    from lfd.sim.own_model import OwnModel

    truth = draw_sim_robot(RobotError(seed=3), np.eye(4))
    nominal = [(b.name, b.mass, np.array(b.ipos)) for b in dynamic_bodies(_spec_with_robot())]
    drawn = [(b.name, b.mass, np.array(b.ipos)) for b in dynamic_bodies(_spec_with_robot(truth))]
    assert len(nominal) == 10 and [n for n, *_ in nominal] == [n for n, *_ in drawn]  # 7 links, palm, 2 fingers
    for i, ((_, m0, c0), (_, m1, c1)) in enumerate(zip(nominal, drawn)):
        assert m1 == pytest.approx(m0 * truth.mass_scale[i], rel=1e-12)
        np.testing.assert_allclose(c1 - c0, truth.com_dp[i], atol=1e-12)
    own = OwnModel(None, TASK)
    m, d, idx = _arm_model(truth)
    q = RobotModel().home
    d.qpos[idx.qpos] = q
    mujoco.mj_forward(m, d)
    own.q[:] = q
    diff = np.abs(d.qfrc_bias[idx.qvel] - own.bias(np.zeros(7), None, np.zeros(7)))
    # 5 % masses and 5 mm centres of mass: a few tenths of a N m on the big joints, not zero, not tens
    assert 0.05 < diff[:4].max() < 3.0
    assert 0.8 <= truth.payload_scale <= 1.2 and truth.payload_scale != 1.0  # the box: known to +-20 %


def test_the_kinematic_draws_of_a_seed_are_unchanged_by_the_dynamic_errors():
    err = RobotError(seed=11)
    a = draw_sim_robot(err, np.eye(4))
    b = draw_sim_robot(err.model_copy(update={"mass_rel": 0.0, "com_mm": 0.0, "friction_rel": 0.0}), np.eye(4))
    np.testing.assert_array_equal(a.dq, b.dq)
    np.testing.assert_array_equal(a.T_R_S, b.T_R_S)
    np.testing.assert_array_equal(a.link_dp, b.link_dp)
    assert np.all(b.mass_scale == 1.0) and np.all(b.friction_scale == 1.0) and not np.any(b.com_dp)
    assert np.any(a.mass_scale != 1.0) and np.any(a.friction_scale != 1.0)


@pytest.fixture(scope="module")
def scripted():
    from lfd.testing.replay import scripted_task

    return scripted_task(TASK, robot_config(), time_scale=0.5, rate=50.0)


def _poisoned(monkeypatch):
    """Between mj_step1 and mj_step2 (where the controller runs) every simulator quantity a Gen3 does not
    measure is NaN; restored before the physics goes on, so the physics is the same."""
    import mujoco

    step1, step2 = mujoco.mj_step1, mujoco.mj_step2
    fields = (
        "qvel",
        "qacc",
        "qfrc_bias",
        "qfrc_passive",
        "qfrc_actuator",
        "xpos",
        "xmat",
        "xipos",
        "site_xpos",
        "site_xmat",
        "cdof",
        "subtree_com",
        "cinert",
        "cvel",
    )
    saved = {}

    def poison1(m, d):
        step1(m, d)
        for f in fields:
            a = getattr(d, f)
            saved[f] = a.copy()
            a[...] = np.nan

    def restore2(m, d):
        if saved:
            for f in fields:
                getattr(d, f)[...] = saved[f]
            saved.clear()
        step2(m, d)

    monkeypatch.setattr(mujoco, "mj_step1", poison1)
    monkeypatch.setattr(mujoco, "mj_step2", restore2)


def test_the_controller_reads_no_simulator_state_but_what_a_gen3_measures(scripted, monkeypatch):
    placement, _ = scripted
    plan = make_plan(placement)
    plan.truth = draw_sim_robot(RobotError(seed=2), placement.T_R_S)
    (a,) = run_trials(plan, np.array([[0.001, -0.001, 0.01]]), workers=1)
    _poisoned(monkeypatch)
    (b,) = run_trials(plan, np.array([[0.001, -0.001, 0.01]]), workers=1)
    assert sum(b.filter["nonfinite_per_joint"]) == 0  # no NaN ever reached the filter
    np.testing.assert_array_equal(a.tau, b.tau)  # the torques the controller sent, to the bit
    np.testing.assert_array_equal(a.q, b.q)
    assert a.interventions == b.interventions
    assert np.isfinite(b.tau).all()


def test_the_poison_catches_a_controller_that_reads_the_true_velocity(scripted, monkeypatch):
    """The check above can fail: a runner that hands the controller MuJoCo's qvel sees NaN and the filter
    replaces the commands."""
    import mujoco

    from lfd.control import estimation

    placement, _ = scripted
    plan = make_plan(placement)
    datas = []  # every MjData made: the scene's is the one with the most bodies

    class Cheat(estimation.VelocityEstimator):
        def __call__(self, q):
            return max(datas, key=lambda md: md[0].nbody)[1].qvel[:7]

    real_data = mujoco.MjData

    def data(m):
        d = real_data(m)
        datas.append((m, d))
        return d

    monkeypatch.setattr(mujoco, "MjData", data)
    monkeypatch.setattr("lfd.sim.trial.VelocityEstimator", Cheat)
    (a,) = run_trials(plan, np.zeros((1, 3)), workers=1)
    _poisoned(monkeypatch)
    (b,) = run_trials(plan, np.zeros((1, 3)), workers=1)
    assert not np.array_equal(a.tau, b.tau)


def test_one_contact_world_whatever_the_step(scripted):
    """Halving the physics step integrates the same contacts: the same outcome, the box where it was to a
    fraction of a millimetre, and the same contact loads (RMS of |F| and |M| over the contact phase within
    10 %). Sample by sample the two trials differ (stick-slip on the chamfer is chaotic: a micrometre moves
    its events), so the comparison is of the loads, as the haptic mismatch is."""
    from lfd.sim.config import ReplayConfig

    placement, _ = scripted
    runs = []
    for sub in (2, 4):
        plan = make_plan(placement, replay=ReplayConfig(workers=1, settle_s=0.5, physics_substeps=sub))
        plan.truth = draw_sim_robot(RobotError(seed=2), placement.T_R_S)
        (r,) = run_trials(plan, np.array([[0.001, -0.001, 0.01]]), workers=1)
        runs.append(r)
    a, b = runs
    assert a.success and b.success
    np.testing.assert_allclose(a.box_pose[-1, :3], b.box_pose[-1, :3], atol=2e-4)
    # the contact phase: the box loads the receptacle by more than its weight
    w = (np.abs(a.wrench[:, 2]) > 1.2 * np.abs(a.wrench[-1, 2])) | (
        np.abs(b.wrench[:, 2]) > 1.2 * np.abs(a.wrench[-1, 2])
    )
    assert w.sum() > 50
    for cols in (slice(0, 3), slice(3, 6)):
        ra, rb = (np.sqrt(np.mean(np.sum(x.wrench[w, cols] ** 2, axis=1))) for x in (a, b))
        assert abs(ra - rb) < 0.1 * ra, (cols, ra, rb)


def test_a_step_that_would_soften_the_contacts_is_refused(scripted):
    from pydantic import ValidationError

    from lfd.sim.config import ReplayConfig
    from lfd.sim.trial_setup import build_model, contact_geoms
    from lfd.world.scene import SOLREF

    with pytest.raises(ValidationError, match="half the contacts' time constant"):
        ReplayConfig(physics_substeps=1)
    # a finer step keeps the material: the contacts' time constant is the scene's, not scaled with the step
    for sub in (2, 4, 8):
        m = build_model(make_plan(scripted[0], replay=ReplayConfig(physics_substeps=sub)))
        assert m.opt.timestep == pytest.approx(0.001 / sub)
        np.testing.assert_array_equal(m.geom_solref[contact_geoms(m), 0], SOLREF[0])


def test_variable_impedance_reads_no_simulator_state_either(scripted, monkeypatch):
    """The tool pose, Jacobian and schedules come from the own model: under the poison nothing NaN reaches
    the filter (one trial: the NaN check alone catches a read; the bit-identity is the test above's)."""
    from lfd.world.scene import T_W_R

    placement, _ = scripted
    plan = make_plan(placement, controller="variable_impedance")
    plan = dataclasses.replace(plan, controller={**plan.controller.model_dump(), "feedforward": True})
    plan.truth = draw_sim_robot(RobotError(seed=2), placement.T_R_S)
    T_R_E = placement.T_R_S @ RobotModel().fk(placement.q).detach().numpy()
    w = np.zeros((len(placement.t), 6))
    w[-len(w) // 4 :, 2] = -3.0  # a demonstrated press near the end
    plan.demo_pose = {"t": placement.t, "R": T_R_E[:, :3, :3], "cov": np.tile(np.eye(7) * 1e-6, (len(w), 1, 1))}
    plan.demo_wrench = {"t": placement.t, "mean": w}
    plan.T_R_S_est = np.linalg.inv(T_W_R(TASK)) @ plan.T_W_S_true
    _poisoned(monkeypatch)
    (b,) = run_trials(plan, np.array([[0.001, -0.001, 0.01]]), workers=1)
    assert sum(b.filter["nonfinite_per_joint"]) == 0
    assert np.isfinite(b.tau).all() and b.controller["feedforward_s"] > 0
