"""replay.engine=native: the controller as MuJoCo actuators stepped in C, against today's python loop."""

import subprocess

import numpy as np
import pytest

from lfd import registry
from lfd.errors import LfdError
from lfd.kinematics.robot import RobotModel
from lfd.sim.config import Displacement, Randomise, ReplayConfig
from lfd.sim.pool import run_trials
from lfd.stages.replay import run_replay
from lfd.testing.replay import scripted_task
from lfd.types import Calibration
from lfd.world.robot_error import IDEAL_DYNAMICS, RobotError
from tests.helpers import stage_context
from tests.sim.test_replay_trials import ROBOT, TASK, make_plan

# seated, seated, landed on the rim (both engines)
DISP = np.array([[0.0, 0.0, 0.0], [0.002, -0.001, 0.03], [0.0, 0.009, 0.0]])


@pytest.fixture(scope="module")
def scripted():
    return scripted_task(TASK, ROBOT, time_scale=0.5, rate=50.0)


@pytest.fixture(scope="module")
def paired(scripted):
    placement, _ = scripted
    out = {}
    for engine in ("python", "native"):
        plan = make_plan(placement, replay=ReplayConfig(workers=1, settle_s=0.5, engine=engine))
        out[engine] = run_trials(plan, DISP, workers=1)
    return out["python"], out["native"]


def _short_plan(placement, **replay):
    """20 reference samples (0.38 s), no hold before or after."""
    plan = make_plan(placement, replay=ReplayConfig(workers=1, start_s=0.0, settle_s=0.1, engine="native", **replay))
    plan.t, plan.qd_hat, plan.d = plan.t[:20], plan.qd_hat[:20], plan.d[:20]
    plan.q_hat = plan.q_hat[:20].copy()
    return plan


def test_native_agrees_with_python_on_paired_trials(paired):
    py, nat = paired
    assert [r.success for r in py] == [r.success for r in nat] == [True, True, False]
    for a, b in zip(py, nat):
        assert a.q.shape == b.q.shape and np.array_equal(a.t, b.t)
        # joint trajectories: within 1.5 mrad on a seated trial, 3 mrad where the box tumbles off the rim
        assert np.abs(a.q - b.q).max() <= (1.5e-3 if a.success else 3e-3)
        assert np.abs(a.tau - b.tau).max() <= (1.0 if a.success else 4.0)  # N*m
        if b.success:  # no torque limit reached, no step faster than the rate limit allows
            assert b.interventions == 0 and b.filter["rate_exceeded_per_joint"] == [0] * 7
        assert set(b.penetration_by_pair_mm) == set(a.penetration_by_pair_mm)
        assert b.penetration_by_pair_mm["arm-environment"] == a.penetration_by_pair_mm["arm-environment"] == 0.0
    for a, b in zip(py[:2], nat[:2]):
        np.testing.assert_allclose(b.box_pose[-1, :3], a.box_pose[-1, :3], atol=1e-4)  # seated within 0.1 mm
        # penetration from MuJoCo contact sensors, every step: as stiff as the python engine's
        assert b.penetration_by_pair_mm["held-fixed"] <= 0.1 and b.penetration_by_pair_mm["pad-held"] <= 0.5
        assert abs(b.grip_penetration_mm - a.grip_penetration_mm) <= 0.15
        # the F/T sensor model on the per-step support reaction: tared, then the seated box's weight
        np.testing.assert_allclose(b.wrench[0, :3], 0.0, atol=0.06)
        np.testing.assert_allclose(b.wrench[-1, :3], [0, 0, -TASK.box_mass * 9.81], atol=0.1)
        np.testing.assert_allclose(b.wrench[-1], a.wrench[-1], atol=0.05)


def test_chunk_hook_is_called_every_chunk_and_steers_the_trials(scripted):
    placement, _ = scripted
    plan = _short_plan(placement, chunk_s=0.005)
    n = plan.n_steps
    calls = []
    (r0, r1) = run_trials(plan, np.zeros((2, 3)), workers=1, on_chunk=lambda c: calls.append(c))
    assert [c.k0 for c in calls] == list(range(0, n, 5)) and all(c.k1 - c.k0 == 5 for c in calls[:-1])
    np.testing.assert_allclose(np.diff([c.t[0] for c in calls]), 0.005, atol=1e-12)
    sub = plan.replay.physics_substeps  # the raw wrench of every physics step
    assert calls[0].wrench_raw is None and calls[1].wrench_raw.shape == (2, 5 * sub, 6)
    assert calls[0].q_target.shape == (2, 5, 7) and calls[0].grip.shape == (2, 5)
    np.testing.assert_allclose(calls[0].q, plan.q_hat[:1].repeat(2, 0), atol=1e-12)  # start on the reference

    def steer(c):  # trial 1's wrist (joint 7) is told to go 0.05 rad further
        c.q_target[1, :, 6] += 0.05

    (s0, s1) = run_trials(plan, np.zeros((2, 3)), workers=1, on_chunk=steer)
    np.testing.assert_array_equal(s0.q, r0.q)  # trials are independent
    assert 0.03 < s1.q[-1, 6] - r1.q[-1, 6] < 0.06


def test_native_torque_limits_hold(scripted):
    placement, _ = scripted
    plan = _short_plan(placement, log_rate_hz=1000.0)
    plan.q_hat[1:] += 0.6  # a huge error after the start
    (r,) = run_trials(plan, np.zeros((1, 3)), workers=1)
    limits = RobotModel().tau_max
    assert np.all(np.abs(r.tau) <= limits + 1e-9) and np.all(r.tau_abs_max <= limits + 1e-9)
    assert np.any(np.isclose(r.tau_abs_max, limits))
    assert r.interventions > 0 and sum(r.filter["clip_per_joint"]) > 0
    # the rate limit is not reproduced natively: it is counted, not applied
    assert sum(r.filter["rate_exceeded_per_joint"]) > 0 and sum(r.filter["rate_per_joint"]) == 0


def test_unsupported_controller_and_hook_without_native_are_one_line(scripted):
    placement, _ = scripted
    plan = make_plan(placement, controller="cartesian_impedance", replay=ReplayConfig(workers=1, engine="native"))
    with pytest.raises(LfdError, match="replay.engine=native: controller=cartesian_impedance") as e:
        run_trials(plan, np.zeros((1, 3)), workers=1)
    assert "\n" not in str(e.value)
    with pytest.raises(LfdError, match="chunk hook needs replay.engine=native"):
        run_trials(make_plan(placement), np.zeros((1, 3)), workers=1, on_chunk=print)


def test_bad_engine_name_is_a_one_line_config_error(lfd_cli, tmp_path):
    r = subprocess.run(
        [lfd_cli, "stages=[demos]", "replay.engine=fast"], cwd=tmp_path, capture_output=True, text=True, timeout=120
    )
    assert r.returncode == 2
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and "replay.engine=\"fast\": Input should be 'python' or 'native'" in lines[0]
    assert not (tmp_path / "outputs").exists()


def test_native_draws_the_same_physics_per_trial(scripted):
    placement, _ = scripted
    out = {}
    for engine in ("python", "native"):
        plan = _short_plan(placement, randomise=Randomise(friction_rel=0.2, softness_rel=0.2))
        plan.replay = plan.replay.model_copy(update={"engine": engine})
        out[engine] = run_trials(plan, np.zeros((2, 3)), workers=1)
    py, nat = out["python"], out["native"]
    assert [r.randomised for r in nat] == [r.randomised for r in py] and nat[0].randomised != nat[1].randomised
    for a, b in zip(py, nat):  # the same sensor noise draws after the physics draws: the same wrench at rest
        np.testing.assert_allclose(b.wrench[:5], a.wrench[:5], atol=0.02)


def test_replay_stage_on_the_native_engine(scripted, tmp_path):
    placement, reference = scripted
    reference.wrench_mean = np.zeros((len(reference.t), 6))
    reference.wrench_cov = np.tile(np.eye(6) * 0.01, (len(reference.t), 1, 1))
    rcfg = ReplayConfig(
        n_trials=2, workers=2, settle_s=0.5, engine="native", displacement=Displacement(pos_mm=1.0, seed=1)
    )
    cal = Calibration(
        dq=np.zeros(7), T_R_S=placement.T_R_S, dq_true=np.zeros(7), T_R_S_true=placement.T_R_S, method="none"
    )
    ctrl = registry.validate_section("controller", {"name": "joint_impedance"})
    rigid = RobotError(
        joint_offset_sigma_deg=0.0, base_pos_sigma_mm=0.0, base_rot_sigma_deg=0.0, link_sigma_mm=0.0, **IDEAL_DYNAMICS
    )
    ctx = stage_context(
        tmp_path, task=TASK, robot=ROBOT, replay=rcfg, controller=ctrl, plugin_dirs=[], robot_error=rigid
    )
    res = run_replay(
        ctx,
        {
            "placement": {"placement": placement},
            "calibration": {"calibration": cal},
            "regressor": {"reference": reference},
        },
    )
    s = res.summary
    assert s["n_trials"] == 2 and s["successes"] == 2 and len(s["trials"]) == 2
    # the default robot (noisy encoders, elastic joints, mass errors, lagging actuators) is refused natively,
    # not run without them
    ctx = stage_context(
        tmp_path / "default",
        task=TASK,
        robot=ROBOT,
        replay=rcfg,
        controller=ctrl,
        plugin_dirs=[],
        robot_error=RobotError(),
    )
    with pytest.raises(LfdError, match="encoder noise and quantisation, elastic joints, mass.*actuator delay"):
        run_replay(
            ctx,
            {
                "placement": {"placement": placement},
                "calibration": {"calibration": cal},
                "regressor": {"reference": reference},
            },
        )
    assert s["penetration_mm_max"] <= 0.2 and s["filter_interventions"] == 0  # a landing box sinks ~ speed x step
    assert all((tmp_path / f).exists() for f in res.figures)
