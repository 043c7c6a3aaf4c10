"""The MuJoCo replay: robot model, closed-loop trials, the filter in the loop, the stage."""

from types import SimpleNamespace

import numpy as np
import pytest

from lfd.kinematics.robot import RobotModel, robot_config
from lfd.sim.config import Displacement, ReplayConfig
from lfd.sim.displacement import sample_displacements
from lfd.sim.pool import run_trials
from lfd.sim.success import seated_checks
from lfd.testing.replay import scripted_plan, scripted_task
from lfd.world.scene import T_W_R
from lfd.world.task import TaskConfig
from tests.helpers import stage_context

TASK = TaskConfig()
ROBOT = robot_config()


@pytest.fixture(scope="module")
def scripted():
    return scripted_task(TASK, ROBOT, time_scale=0.5, rate=50.0)


def make_plan(
    placement, controller="joint_impedance", dq_true=None, dq_est=None, q_shift=None, replay=None, truth=None
):
    q = placement.q + (0 if q_shift is None else q_shift)
    extra = {k: v for k, v in (("dq_true", dq_true), ("dq_est", dq_est), ("truth", truth)) if v is not None}
    return scripted_plan(placement, TASK, ROBOT, replay, controller, q_hat=q, **extra)


def test_robot_model_matches_the_kinematics():
    import mujoco

    from lfd.sim.robot import RobotIndex, add_robot, robot_spec
    from lfd.world.scene import build_scene

    cfg = robot_config({"armature": 0.2, "damping": 0.7})
    m = robot_spec(cfg).compile()
    d = mujoco.MjData(m)
    gm = RobotModel(cfg)
    rng = np.random.default_rng(0)
    q = gm.home + rng.uniform(-0.5, 0.5, (5, 7))
    T = gm.fk(q).numpy()
    site = m.site("tool").id
    for i in range(5):
        d.qpos[:7] = q[i]
        mujoco.mj_kinematics(m, d)
        np.testing.assert_allclose(d.site_xpos[site], T[i, :3, 3], atol=1e-12)
        np.testing.assert_allclose(d.site_xmat[site].reshape(3, 3), T[i, :3, :3], atol=1e-12)
    np.testing.assert_allclose(m.dof_armature[:7], 0.2)
    np.testing.assert_allclose(m.dof_damping[:7], 0.7)
    np.testing.assert_allclose(m.actuator_ctrlrange[:7, 1], [39, 39, 39, 39, 9, 9, 9])
    # in the scene: base where asked, gripper {G} at {E}
    spec = build_scene(TASK)
    T_W_S = T_W_R(TASK) @ np.array([[0, -1, 0, -0.1], [1, 0, 0, -0.4], [0, 0, 1, -0.05], [0, 0, 0, 1.0]])
    add_robot(spec, TASK, T_W_S)
    m = spec.compile()
    idx = RobotIndex.of(m, TASK)
    d = mujoco.MjData(m)
    d.qpos[idx.qpos] = q[0]
    mujoco.mj_kinematics(m, d)
    np.testing.assert_allclose(d.site_xpos[idx.tool_site], (T_W_S @ T[0])[:3, 3], atol=1e-12)
    np.testing.assert_allclose(d.site("rgrip_G").xpos, (T_W_S @ T[0])[:3, 3], atol=1e-12)


def test_nominal_trial_seats_the_box(scripted):
    placement, _ = scripted
    (r,) = run_trials(make_plan(placement), np.zeros((1, 3)), workers=1)
    assert r.success, r.checks
    assert r.checks["released"]
    assert r.interventions == 0
    # stiff contacts: the box sinks <= 0.1 mm into the receptacle, the pads <= 0.5 mm into the box
    assert r.penetration_by_pair_mm["held-fixed"] <= 0.1 and r.penetration_by_pair_mm["pad-held"] <= 0.5
    assert r.penetration_mm == r.penetration_by_pair_mm["held-fixed"]
    assert r.penetration_by_pair_mm["arm-environment"] == 0.0  # the nominal path touches nothing with the arm
    # the F/T sensor model: tared at rest, so the first samples are noise only (box mean of 10 samples)
    np.testing.assert_allclose(r.wrench[0, :3], 0.0, atol=0.06)
    # seated and released: the box's weight rests on {R}
    np.testing.assert_allclose(r.wrench[-1, :3], [0, 0, -TASK.box_mass * 9.81], atol=0.1)
    assert r.q.shape == r.tau.shape == (len(r.t), 7) and r.box_pose.shape == (len(r.t), 7)


def test_cartesian_impedance_seats_the_box_too(scripted):
    placement, _ = scripted
    (r,) = run_trials(make_plan(placement, controller="cartesian_impedance"), np.zeros((1, 3)), workers=1)
    assert r.success, r.checks
    assert r.interventions == 0


def test_large_displacement_fails(scripted):
    placement, _ = scripted
    (r,) = run_trials(make_plan(placement), np.array([[0.0, 0.009, 0.0]]), workers=1)
    assert not r.success and r.checks["z_mm"] > 5  # landed on the rim


def test_filter_holds_the_limits_in_the_loop(scripted):
    placement, _ = scripted
    # the reference jumps by 0.6 rad on every joint after the start: a huge error
    plan = make_plan(placement, replay=ReplayConfig(workers=1, start_s=0.0, settle_s=0.0, log_rate_hz=1000.0))
    plan.t, plan.qd_hat, plan.d = plan.t[:20], plan.qd_hat[:20], plan.d[:20]
    plan.q_hat = plan.q_hat[:20].copy()
    plan.q_hat[1:] += 0.6
    (r,) = run_trials(plan, np.zeros((1, 3)), workers=1)
    limits = RobotModel().tau_max
    assert np.all(np.abs(r.tau) <= limits + 1e-12)
    assert np.all(r.tau_abs_max <= limits + 1e-12)
    assert np.any(np.isclose(r.tau_abs_max, limits))  # it was driven there
    assert r.interventions > 0 and sum(r.filter["clip_per_joint"]) > 0
    assert np.all(np.abs(np.diff(r.tau, axis=0)) <= 2000.0 * 1e-3 + 1e-9)  # rate limit (1 kHz log)


def test_displacements_seeded():
    a = sample_displacements(Displacement(seed=3), 5, np.random.default_rng(0))
    b = sample_displacements(Displacement(seed=3), 5, np.random.default_rng(1))
    np.testing.assert_array_equal(a, b)
    u = sample_displacements(Displacement(distribution="uniform", pos_mm=2, yaw_deg=4), 400, np.random.default_rng(0))
    assert np.abs(u[:, :2]).max() <= 2e-3 and np.abs(u[:, 2]).max() <= np.deg2rad(4)
    assert np.all(sample_displacements(Displacement(pos_mm=0, yaw_deg=0), 3, np.random.default_rng(0)) == 0)
    assert np.all(sample_displacements(Displacement(scale=0), 3, np.random.default_rng(0)) == 0)


def test_demonstrated_displacements_have_the_spread_of_the_demonstrations_box_starts():
    """distribution=demonstrated draws as the synthetic demonstrations draw their box starts (normal
    task.held_sigma around task.part_start, plus uniform task.held_spread), pos_mm / yaw_deg unused; scale applies."""
    from types import SimpleNamespace

    from lfd import registry
    from lfd.errors import ConfigError
    from lfd.sim.displacement import demonstrated_spread, displacement_sigma

    registry.load_builtins()
    demos = registry.validate_section("demos", {"name": "synthetic"})  # the config's demos section
    spread = demonstrated_spread(demos, TASK)
    sigma_m, sigma_deg = TASK.held_sigma
    assert (spread.sigma_m, spread.sigma_deg) == (sigma_m, sigma_deg) == (0.015, 5.0)
    cfg = Displacement(distribution="demonstrated", pos_mm=0.0, yaw_deg=0.0)
    d = sample_displacements(cfg, 4000, np.random.default_rng(0), spread)
    assert np.std(d[:, :2]) == pytest.approx(sigma_m, rel=0.05)
    assert np.degrees(np.std(d[:, 2])) == pytest.approx(sigma_deg, rel=0.05)
    half = sample_displacements(cfg.model_copy(update={"scale": 0.5}), 4000, np.random.default_rng(0), spread)
    np.testing.assert_allclose(half, 0.5 * d, atol=1e-15)
    assert displacement_sigma(cfg, spread) == pytest.approx((1e3 * sigma_m, sigma_deg))
    # with a uniform spread of the starts too: its variance adds
    wide = demonstrated_spread(demos, TASK.model_copy(update={"held_spread": (0.03, 0.0)}))
    w = sample_displacements(cfg, 4000, np.random.default_rng(0), wide)
    assert np.std(w[:, :2]) == pytest.approx(np.hypot(sigma_m, 0.03 / np.sqrt(3)), rel=0.05)
    with pytest.raises(ConfigError, match="expected demos=synthetic"):
        demonstrated_spread(SimpleNamespace(name="c3d"), TASK)
    with pytest.raises(ConfigError, match="distribution=demonstrated"):
        sample_displacements(cfg, 3, np.random.default_rng(0))


def test_seated_checks():
    c = TaskConfig()
    assert seated_checks(np.array([0.001, -0.001, 0.0005]), np.eye(3), False, c)["success"]
    assert not seated_checks(np.array([0.001, -0.001, 0.0005]), np.eye(3), True, c)["success"]  # still held
    assert not seated_checks(np.array([0.0, 0.0, 0.015]), np.eye(3), False, c)["success"]


def test_stage_with_worker_pool(scripted, tmp_path):
    from lfd import registry
    from lfd.stages.replay import run_replay
    from lfd.types import Calibration, Replay
    from lfd.world.robot_error import IDEAL_DYNAMICS, RobotError, robot_truth

    placement, reference = scripted
    reference.wrench_mean = np.zeros((len(reference.t), 6))
    reference.wrench_cov = np.tile(np.eye(6) * 0.01, (len(reference.t), 1, 1))
    rcfg = ReplayConfig(n_trials=3, workers=2, settle_s=0.5, displacement=Displacement(pos_mm=2.0, seed=1))
    exact = RobotError(
        joint_offset_sigma_deg=0.0,
        base_pos_sigma_mm=0.0,
        base_rot_sigma_deg=0.0,
        link_sigma_mm=0.0,
        friction_rel=0.0,
        **IDEAL_DYNAMICS,
    )
    dq, T = robot_truth(exact, placement.T_R_S)
    cal = Calibration(dq=np.zeros(7), T_R_S=placement.T_R_S, dq_true=dq, T_R_S_true=T, method="none")
    ctrl = registry.validate_section("controller", {"name": "joint_impedance"})
    ctx = stage_context(
        tmp_path, task=TASK, robot=ROBOT, replay=rcfg, controller=ctrl, plugin_dirs=[], robot_error=exact
    )
    res = run_replay(
        ctx,
        {
            "placement": {"placement": placement},
            "calibration": {"calibration": cal},
            "regressor": {"reference": reference},
        },
    )
    rep = res.artefacts["replay"]
    assert isinstance(rep, Replay) and rep.q.shape[0] == 3 and rep.wrench.shape[2] == 6
    s = res.summary
    for key in (
        "n_trials",
        "successes",
        "success_rate",
        "ci95",
        "trials",
        "haptic_mismatch",
        "filter_interventions",
        "realtime_factor",
        "penetration_mm_max",
        "calibration",
    ):
        assert key in s
    assert s["n_trials"] == 3 and len(s["trials"]) == 3
    assert set(s["haptic_mismatch"]["torque_rmse_Nm"]) == {"x", "y", "z"}
    assert "wrench_rmse" in s["trials"][0] and "peak_tau_z_Nm" in s["trials"][0]
    assert all((tmp_path / f).exists() for f in res.figures) and len(res.figures) == 2
    # a robot without errors puts the tool where the plan says at the grasp (tracking lag only)
    assert s["release"]["tool_grasp_mm_mean"] < 1.0 and s["trials"][0]["release"]["seat_mm"] >= 0
    # the summary says what the robot perceived: the default replay is blind, its box at task.box_start
    assert s["perception"]["mode"] == "blind" and s["perception"]["held"] == "not observed"
    assert s["held_nominal"]["source"] == "task" and s["held_nominal"]["x_mm"] == pytest.approx(1e3 * TASK.box_start[0])
    assert s["displacement"]["distribution"] == "normal" and s["displacement"]["pos_mm"] == 2.0


def test_grasp_box_start_is_under_the_planned_grasp(scripted):
    from lfd.sim.held_start import grasp_held_start

    placement, _ = scripted
    b = grasp_held_start(placement.t, placement.q, placement.d, placement.T_R_S, TASK, ROBOT)
    np.testing.assert_allclose(b, TASK.box_start, atol=1e-5)  # the scripted path grasps the box there
    assert grasp_held_start(placement.t, placement.q, np.full(len(placement.t), 0.085), placement.T_R_S, TASK) is None


def test_render_contact_sheet(scripted, tmp_path):
    mujoco = pytest.importorskip("mujoco")
    from lfd.sim.render import render_trial

    try:
        mujoco.Renderer(mujoco.MjModel.from_xml_string("<mujoco/>"), 16, 16).close()
    except Exception as e:  # no EGL/OSMesa here
        pytest.skip(f"no offscreen GL: {e}")
    placement, _ = scripted
    plan = make_plan(placement)
    plan.t, plan.q_hat, plan.qd_hat, plan.d = plan.t[:50], plan.q_hat[:50], plan.qd_hat[:50], plan.d[:50]
    p = render_trial(plan, np.zeros(3), 2, tmp_path / "frames.png", size=(60, 80))
    assert (tmp_path / "frames.png").stat().st_size > 5000 and p.endswith("frames.png")


def _nested_job(placement):
    import multiprocessing as mp

    (r,) = run_trials(make_plan(placement, replay=ReplayConfig(settle_s=0.0)), np.zeros((1, 3)), workers=2)
    return mp.get_start_method(allow_none=True), bool(len(r.t) > 0 and np.isfinite(r.wrench).all())


@pytest.mark.slow
def test_trial_pool_inside_a_joblib_worker(scripted):
    """Hydra's joblib launcher runs a job in a loky worker; the trial pool must still start."""
    from joblib import Parallel, delayed

    placement, _ = scripted
    short = SimpleNamespace(
        t=placement.t[:40], q=placement.q[:40], qd=placement.qd[:40], d=placement.d[:40], T_R_S=placement.T_R_S
    )
    outs = Parallel(n_jobs=2, backend="loky")(delayed(_nested_job)(short) for _ in range(2))
    assert outs == [("loky", True)] * 2  # the trial ran; the worker's own start method is restored


FLAKY = """\
from lfd.control.controllers import JointImpedance, JointImpedanceParams
from lfd.registry import register


@register("controller", "flaky", JointImpedanceParams)
class Flaky(JointImpedance):
    def __call__(self, k, s):
        if k > 20:
            raise ValueError("torque table exhausted")
        return super().__call__(k, s)
"""


@pytest.mark.parametrize("workers", [1, 2])
def test_plugin_controller_error_names_the_plugin_from_a_worker(scripted, tmp_path, workers):
    """A plugin controller raising inside a trial: one line naming it, its file and line, whether the
    trial ran here or in a spawned worker (whose traceback the parent never sees)."""
    from lfd import registry
    from lfd.errors import LfdError

    (tmp_path / "flaky.py").write_text(FLAKY)
    registry.discover([tmp_path])
    placement, _ = scripted
    plan = make_plan(placement, controller="flaky", replay=ReplayConfig(workers=workers, settle_s=0.5))
    plan.plugin_dirs = [str(tmp_path)]
    with pytest.raises(LfdError) as e:
        run_trials(plan, np.zeros((2, 3)), workers=workers)
    msg = str(e.value)
    assert "\n" not in msg
    assert "plugin controller 'flaky' raised ValueError: torque table exhausted" in msg
    assert f"{tmp_path / 'flaky.py'}:9" in msg and "stage replay" in msg


def test_the_velocity_loops_gain_orders_the_cartesian_chatter(scripted):
    """On elastic joints (the default robot_error's, no kinematic errors) the tool damping that the velocity
    loop's rule admits (lfd.control.velocity_loop) rarely meets the torque-rate limit; twice the rule's damping
    meets it on many steps: the loop, not the arm, decides the chatter."""
    from lfd.sim.true_arm import draw_sim_robot
    from lfd.world.robot_error import RobotError

    placement, _ = scripted
    exact = {"joint_offset_sigma_deg": 0, "base_pos_sigma_mm": 0, "base_rot_sigma_deg": 0, "link_sigma_mm": 0}
    truth = draw_sim_robot(RobotError(**exact), placement.T_R_S, ROBOT)
    counts = {}
    for d in (40.0, 100.0):  # loop gain 0.50 and 1.11 on this plan's postures (8 and 4462 steps when written)
        ctrl = {"name": "cartesian_impedance", "pos_damping": d}
        (r,) = run_trials(make_plan(placement, controller=ctrl, truth=truth), np.zeros((1, 3)), workers=1)
        counts[d] = r.interventions
    assert counts[100.0] > 10 * max(counts[40.0], 10), counts
