"""Replays in new situations: the frames drawn, observed and moved; the reference moved with the box;
infeasible situations reported apart; real MuJoCo trials on a scripted task."""

import dataclasses
import json
import subprocess
import sys
from types import SimpleNamespace

import numpy as np
import pytest

from lfd import registry
from lfd.errors import ConfigError
from lfd.geometry import se3_inv, so3_log
from lfd.kinematics.robot import robot_config
from lfd.sim.config import ReplayConfig, Situations
from lfd.sim.situation_frames import box_frame, draw_situations, frames_for
from lfd.sim.situation_references import expected_box, oracle_reference, reference_for
from lfd.sim.situations import follows_box, observes, perceiving, run_situations
from lfd.testing.replay import scripted_plan, scripted_task
from lfd.world.markers import MarkersConfig
from lfd.world.robot_error import RobotTruth
from lfd.world.scene import T_W_R
from lfd.world.task import TaskConfig
from tests.helpers import composed

TASK = TaskConfig()
ROBOT = robot_config()


@pytest.fixture(scope="module")
def scripted():
    return scripted_task(TASK, ROBOT, time_scale=0.5, rate=50.0)


def make_cfg(n=2, perception="blind", **situations):
    replay = ReplayConfig(
        n_trials=n,
        workers=1,
        settle_s=0.5,
        held_nominal="task",
        perception=perception,
        situations=Situations(enabled=True, **situations),
    )
    return SimpleNamespace(
        task=TASK,
        robot=ROBOT,
        replay=replay,
        markers=MarkersConfig.model_validate(composed("markers", "box")),
        cost=registry.validate_section("cost", {"name": "manipulability"}),
        solver=registry.validate_section("solver", {"name": "pmp"}),
        base_optimiser=registry.validate_section("base_optimiser", {"name": "grid"}),
        demos=registry.validate_section("demos", {"name": "synthetic"}),
    )


def make_plan(placement, replay):
    return scripted_plan(placement, TASK, ROBOT, replay)


def exact_truth(placement):
    return RobotTruth(
        dq=np.zeros(7),
        T_R_S=np.asarray(placement.T_R_S, float),
        link_dp=np.zeros((8, 3)),
        stiffness=np.full(7, np.inf),
        encoder_noise=0.0,
    )


def test_draws_have_the_level_magnitude_in_varied_directions():
    sits = draw_situations(Situations(held_mm=20, held_yaw_deg=15, fixed_mm=50), 40, np.random.default_rng(0))
    b = np.array([s.held for s in sits])
    r = np.array([s.fixed for s in sits])
    np.testing.assert_allclose(np.hypot(b[:, 0], b[:, 1]), 0.02)
    np.testing.assert_allclose(np.abs(np.degrees(b[:, 2])), 15.0)
    np.testing.assert_allclose(np.hypot(r[:, 0], r[:, 1]), 0.05)
    assert (b[:, 2] > 0).any() and (b[:, 2] < 0).any() and np.ptp(np.arctan2(b[:, 1], b[:, 0])) > 4.0


def test_a_moved_receptacle_moves_the_base_and_the_table_box_relative_to_R(scripted):
    placement, _ = scripted
    cfg = make_cfg(fixed_mm=100, fixed_yaw_deg=10, observe=False)
    plan = make_plan(placement, cfg.replay)
    sit = draw_situations(cfg.replay.situations, 1, np.random.default_rng(1))[0]
    ts = frames_for(cfg, plan, placement.T_R_S, sit, np.zeros(3), np.random.default_rng(0))
    T_WR1 = sit.T_W_R(T_W_R(TASK))
    # the robot and the box stay where they are on the table ({W}); only {R} moved
    np.testing.assert_allclose(T_WR1 @ ts.T_R_S_true, plan.T_W_S_true, atol=1e-12)
    np.testing.assert_allclose(T_WR1 @ ts.B0_true, T_W_R(TASK) @ box_frame(TASK, TASK.box_start), atol=1e-12)
    np.testing.assert_allclose(ts.T_R_S_est, ts.T_R_S_true, atol=1e-12)  # exact calibration, exact observation
    assert np.hypot(*(ts.T_R_S_true[:2, 3] - placement.T_R_S[:2, 3])) > 0.05
    # observed by the mocap: near the truth (marker noise), not equal to it
    cfg = make_cfg(fixed_mm=100, held_mm=20)
    ts = frames_for(cfg, plan, placement.T_R_S, sit, np.zeros(3), np.random.default_rng(0))
    e = se3_inv(ts.B0_true) @ ts.B0_obs
    assert 1e-6 < np.linalg.norm(e[:3, 3]) < 5e-4 and np.linalg.norm(so3_log(e[:3, :3])) < np.radians(0.5)


def test_oracle_moves_the_approach_with_the_box_and_keeps_the_insertion(scripted):
    _, ref = scripted
    D = box_frame(TASK, [0.02, -0.01, np.radians(15)]) @ se3_inv(box_frame(TASK, [0.0, 0.0, 0.0]))
    moved = oracle_reference(ref, D, TASK, ReplayConfig())
    np.testing.assert_allclose(moved.p[0], D[:3, :3] @ ref.p[0] + D[:3, 3], atol=1e-12)
    np.testing.assert_allclose(moved.p[-1], ref.p[-1], atol=1e-12)
    np.testing.assert_allclose(moved.R[-1], ref.R[-1], atol=1e-12)
    assert moved.regressor == ref.regressor


@pytest.mark.parametrize("regressor, seated", [("oracle", True), ("gmr", False)])
def test_box_moved_20mm_is_seated_by_the_moved_reference_and_missed_by_the_rigid_one(scripted, regressor, seated):
    """Real MuJoCo trials: the box 20 mm / 15 deg away; the reference that follows the observed box seats it, the
    reference kept in {R} misses it."""
    placement, ref = scripted
    cfg = make_cfg(n=1, held_mm=20, held_yaw_deg=15)
    plan = make_plan(placement, cfg.replay)
    results, s = run_situations(
        cfg,
        plan,
        placement,
        SimpleNamespace(T_R_S=placement.T_R_S),
        dataclasses.replace(ref, regressor=regressor),
        None,
        exact_truth(placement),
        np.zeros((1, 3)),
        np.random.default_rng(0),
    )
    assert s["n_feasible"] == 1 and len(results) == 1
    assert results[0].success is seated and s["trials"][0]["success"] is seated
    if seated:
        assert s["trials"][0]["in_hand_mm"] < 3.0


def test_an_unreachable_box_is_reported_infeasible_and_not_run(scripted):
    placement, ref = scripted
    cfg = make_cfg(n=2, held_mm=700)
    plan = make_plan(placement, cfg.replay)
    results, s = run_situations(
        cfg,
        plan,
        placement,
        SimpleNamespace(T_R_S=placement.T_R_S),
        dataclasses.replace(ref, regressor="oracle"),
        None,
        exact_truth(placement),
        np.zeros((2, 3)),
        np.random.default_rng(0),
    )
    assert results == [] and s["n_infeasible"] == 2 and s["n_feasible"] == 0 and s["success_rate"] is None
    assert {t["reason"] for t in s["trials"]} <= {"tracking", "limits"}
    assert all(t["track_err_mm_max"] > 1.0 or t["reason"] == "limits" for t in s["trials"])


def test_situations_need_box_markers_and_the_python_engine(scripted):
    placement, ref = scripted
    cfg = make_cfg()
    cfg.markers = MarkersConfig()
    plan = make_plan(placement, cfg.replay)
    args = (
        placement,
        SimpleNamespace(T_R_S=placement.T_R_S),
        dataclasses.replace(ref, regressor="tpgmm"),
        None,
        exact_truth(placement),
        np.zeros((2, 3)),
        np.random.default_rng(0),
    )
    with pytest.raises(ConfigError, match="expected markers=box"):
        run_situations(cfg, plan, *args)
    cfg = make_cfg()
    cfg.replay = cfg.replay.model_copy(update={"engine": "native"})
    with pytest.raises(ConfigError, match="expected replay.engine=python"):
        run_situations(cfg, plan, *args)


def test_default_replay_has_no_situations():
    assert ReplayConfig().situations.enabled is False
    assert "situations" not in ReplayConfig().model_dump(exclude_defaults=True)


@pytest.mark.slow
def test_cli_tpgmm_follows_a_moved_box_where_gmr_misses(lfd_cli, tmp_path):
    """The user's command: demonstrations in varying frames, replays with the box 20 mm / 15 deg away (and the
    trial's own displacement observed too: what this compares is following the box, not perception). At the
    smoke size (10 s demonstrations, a 3 x 3 grid of bases): the outcome is the default size's, in half the time."""
    common = [
        "scale=smoke",
        "markers=box",
        "task.held_spread=[0.025,20]",
        "task.fixed_spread=[0.1,15]",
        "demos.n_trials=8",
        "replay.n_trials=2",
        "replay.workers=1",
        "replay.situations.enabled=true",
        "replay.situations.held_mm=20",
        "replay.situations.held_yaw_deg=15",
        "replay.situations.observe_displacement=true",
        f"cache_dir={tmp_path / 'cache'}",
    ]
    out = {}
    for reg in ("tpgmm", "gmr"):
        run = tmp_path / reg  # each run its own Hydra folder (lfd refuses one that holds another run's .hydra/)
        r = subprocess.run(
            [lfd_cli, f"regressor={reg}", f"run_dir={run}", f"hydra.run.dir={tmp_path / ('hydra_' + reg)}", *common],
            cwd=tmp_path,
            capture_output=True,
            text=True,
            timeout=900,
        )
        assert r.returncode == 0, r.stderr
        out[reg] = json.loads((run / "summary.json").read_text())["replay"]
    assert out["tpgmm"]["situations"]["regressor"] == "tpgmm" and out["tpgmm"]["situations"]["n_feasible"] == 2
    assert out["tpgmm"]["successes"] == 2 and out["gmr"]["successes"] == 0
    # the level table over both runs: one row per regressor, the trials pooled, the figure written
    r = subprocess.run(
        [sys.executable, "-m", "lfd.studies.generalisation", str(tmp_path)],
        cwd=tmp_path,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert r.returncode == 0, r.stderr
    table = {row["regressor"]: row for row in json.loads((tmp_path / "generalisation.json").read_text())}
    assert table["tpgmm"]["successes"] == 2 and table["tpgmm"]["n"] == 2 and table["gmr"]["successes"] == 0
    assert table["tpgmm"]["held_mm"] == 20 and table["tpgmm"]["where"] == "inside"
    # what each regressor observed, in the table: the held part (and here the displacement); gmr does not use it
    assert table["tpgmm"]["observes"] == "held part + displacement; uses it"
    assert table["gmr"]["observes"] == "held part + displacement; does not use the held part"
    assert out["gmr"]["perception"]["mode"] == "blind" and out["gmr"]["perception"]["displacement_observed"]
    assert (tmp_path / "generalisation.png").stat().st_size > 0 and "| tpgmm | 20 | 15 |" in r.stdout


def test_generalisation_table_refuses_a_folder_without_situated_runs(tmp_path):
    r = subprocess.run(
        [sys.executable, "-m", "lfd.studies.generalisation", str(tmp_path)],
        cwd=tmp_path,
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert r.returncode == 2 and "Traceback" not in r.stderr
    assert r.stderr.strip() == (
        f"lfd.studies.generalisation: {tmp_path}: no summary.json with replay.situations "
        "below this folder; expected a multirun of +experiment=generalisation"
    )


def test_regenerator_gives_the_stored_models_reference_for_every_frame():
    """The situated replay's regeneration (model and frame-wise GMR built once) is regenerate()'s: the same
    formulas on differently batched products, equal to 1e-12 (bit-identical on one CPU, not across CPUs:
    an AMD EPYC gives 4e-15 differences in 6 of 7503 elements)."""
    from lfd.sim.situation_references import Regenerator
    from lfd.stats.reference import regress
    from lfd.stats.tpgmm import nominal_frames, regenerate
    from lfd.testing.frames import framed_trajectories

    trajs, frames = framed_trajectories(5, 600, rng=2)
    reg = registry.build("regressor", {"name": "tpgmm", "figures": False, "n_components": 12})
    reg.task_frames, reg.query_frames = frames, nominal_frames(TASK)
    res = regress(reg, trajs, seed=0)
    regen = Regenerator(res.gmm, res.reference.t)
    for dx, yaw in ((0.0, 0.0), (0.02, 15.0), (-0.04, -30.0)):
        B0 = box_frame(TASK, np.asarray(TASK.box_start) + [dx, -dx / 2, np.radians(yaw)])
        got = regen({"B0": B0, "R": np.eye(4)})
        want = regenerate(res.gmm, {"B0": B0, "R": np.eye(4)}, res.reference.t)
        for a, b in zip(got, want):
            np.testing.assert_allclose(a, b, rtol=0, atol=1e-12)


def test_one_batched_resolve_gives_every_trials_own_solution_and_verdict(scripted):
    """All trials' situations re-solved in one batch (trial i: its base and its reference) give what
    one solve per trial gives: postures to 1e-8 rad (float rounding of differently shaped products, carried
    through ~2000 steps: ~3e-9 rad), the tracking error to 1e-7 mm, the same verdicts."""
    from lfd.sim.situation_references import Resolver

    placement, ref = scripted
    cfg = make_cfg(n=4, held_mm=20, held_yaw_deg=15, fixed_mm=50)
    plan = make_plan(placement, cfg.replay)
    rng = np.random.default_rng(3)
    sits = draw_situations(cfg.replay.situations, 3, rng)
    frames = [frames_for(cfg, plan, placement.T_R_S, s, np.zeros(3), rng) for s in sits]
    nominal = box_frame(TASK, TASK.box_start)
    refs = [oracle_reference(ref, ts.B0_obs @ se3_inv(nominal), TASK, cfg.replay) for ts in frames]
    bases = [ts.T_R_S_est for ts in frames]
    # and a box out of reach: infeasible either way
    refs.append(
        oracle_reference(
            ref, box_frame(TASK, np.asarray(TASK.box_start) + [0.7, 0.0, 0.0]) @ se3_inv(nominal), TASK, cfg.replay
        )
    )
    bases.append(bases[0])
    resolve = Resolver(cfg, placement.q[0])
    batched = resolve.many(refs, bases)
    separate = [resolve(r, T) for r, T in zip(refs, bases)]
    assert [b[1] for b in batched] == [s[1] for s in separate]
    assert [b[1] for b in batched] == ["ok"] * 3 + ["tracking"]
    for (qb, _, eb), (qs, _, es) in zip(batched, separate):
        np.testing.assert_allclose(qb, qs, atol=1e-8, rtol=0)
        assert abs(eb["track_err_mm_max"] - es["track_err_mm_max"]) < 1e-7
    # trial i's solution tracks trial i's reference, not trial 0's
    assert not np.allclose(batched[1][0], batched[0][0], atol=1e-3)


@pytest.mark.parametrize("observe", [True, False])
def test_the_trials_displacement_is_unobserved_unless_asked(scripted, observe):
    """The mocap sees the box at the situation's own start; the trial's displacement is in the truth only,
    unless replay.situations.observe_displacement=true."""
    placement, _ = scripted
    disp = np.array([0.006, -0.004, np.radians(4.0)])
    tol = 5e-4 if observe else 1e-12  # the mocap's noise, or the exact frame
    seen = {}
    for flag in (False, True):
        cfg = make_cfg(held_mm=20, observe=observe, observe_displacement=flag)
        plan = make_plan(placement, cfg.replay)
        sit = draw_situations(cfg.replay.situations, 1, np.random.default_rng(1))[0]
        ts = frames_for(cfg, plan, placement.T_R_S, sit, disp, np.random.default_rng(0))
        np.testing.assert_allclose(ts.B0_true, box_frame(TASK, ts.box_start + disp), atol=1e-12)
        seen[flag] = ts
    nominal = box_frame(TASK, seen[False].box_start)
    assert np.abs(seen[False].B0_obs[:3, 3] - nominal[:3, 3]).max() < tol  # the displacement is not in it
    assert np.linalg.norm(seen[False].B0_obs[:2, 3] - seen[False].B0_true[:2, 3]) > 6e-3
    assert np.abs(seen[True].B0_obs[:3, 3] - seen[True].B0_true[:3, 3]).max() < tol  # it is


def test_perceiving_and_blind_select_different_references(scripted):
    """gmr's reference: blind, fixed in {R}; perceiving (replay.perception=mocap), moved by the observed box's
    offset from the box the plan grasps. tpgmm regenerates either way; oracle moves either way."""
    placement, ref = scripted
    assert follows_box("gmr", "blind") is None and follows_box("gmr", "mocap") == "moved"
    assert follows_box("tpgmm", "blind") == "regenerated" and follows_box("oracle", "blind") == "moved"
    cfg = make_cfg(perception="mocap")
    sc = perceiving(cfg.replay.situations)
    assert sc.enabled and sc.observe_displacement and not (sc.held_mm or sc.fixed_mm)
    plan = make_plan(placement, cfg.replay)
    disp = np.array([0.008, 0.003, np.radians(3.0)])
    sit = draw_situations(sc, 1, np.random.default_rng(0))[0]
    ts = frames_for(cfg, plan, placement.T_R_S, sit, disp, np.random.default_rng(0), sc)
    B = expected_box(cfg, placement, np.asarray(TASK.box_start))
    gmr = dataclasses.replace(ref, regressor="gmr")
    blind = reference_for(cfg, gmr, None, ts, B, follows_box("gmr", "blind"))
    seen = reference_for(cfg, gmr, None, ts, B, follows_box("gmr", "mocap"))
    assert blind is gmr
    D = ts.B0_obs @ se3_inv(B)
    np.testing.assert_allclose(seen.p[0], D[:3, :3] @ ref.p[0] + D[:3, 3], atol=1e-12)
    assert np.linalg.norm(seen.p[0] - ref.p[0]) > 7e-3  # the displacement, seen
    # the summary says which ran
    assert observes("gmr", "blind", None)["held"] == "not observed"
    o = observes("gmr", "mocap", sc)
    assert o["mode"] == "mocap" and o["displacement_observed"] and "moved" in o["reference"] and not o["situated"]


def test_a_perceiving_robot_grasps_a_displaced_box_a_blind_one_misses(scripted):
    """Real MuJoCo trials, the box displaced 15 mm: replay.perception=mocap seats it, the blind plan does not."""
    from lfd.sim.pool import run_trials

    placement, ref = scripted
    disp = np.array([[0.0, 0.015, 0.0]])
    cfg = make_cfg(n=1, perception="mocap")
    plan = make_plan(placement, cfg.replay)
    sc = perceiving(cfg.replay.situations)
    results, s = run_situations(
        cfg,
        plan,
        placement,
        SimpleNamespace(T_R_S=placement.T_R_S),
        dataclasses.replace(ref, regressor="gmr"),
        None,
        exact_truth(placement),
        disp,
        np.random.default_rng(0),
        sc=sc,
    )
    assert s["perception"]["displacement_observed"] and results[0].success
    (blind,) = run_trials(plan, disp, workers=1)
    assert not blind.success
