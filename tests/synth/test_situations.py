"""Demonstrations in varying frames: the box start and the receptacle drawn per trial, markers on the
box, and the filter stage's task frames {B0} and {R} recovered from the C3D files against the truth."""

import numpy as np
import pytest

from lfd import registry
from lfd.composition import compose_checked
from lfd.errors import ConfigError, InputError
from lfd.geometry import se3_inv, so3_log
from lfd.stages.filter import run_filter
from lfd.synth.demos import cache_key
from lfd.synth.params import SyntheticParams
from lfd.world.markers import MarkersConfig, resolve_layout
from lfd.world.scene import T_W_R
from lfd.world.situations import draw_situation, situation_rng
from lfd.world.task import TaskConfig
from tests.helpers import composed, stage_context
from tests.synth.conftest import SHORT, make_ctx, run_demos

SPREAD = {**SHORT, "n_trials": 4}
SPREAD_TASK = TaskConfig(held_spread=(0.05, 30.0), fixed_spread=(0.1, 45.0))


@pytest.fixture(scope="module")
def box_markers():
    return MarkersConfig.model_validate(composed("markers", "box"))


@pytest.fixture(scope="module")
def spread_run(tmp_path_factory, box_markers):
    tmp = tmp_path_factory.mktemp("situations")
    ctx = make_ctx(tmp, SPREAD, seed=3, markers=box_markers, task=SPREAD_TASK)
    demos = run_demos(ctx, SPREAD)
    fctx = stage_context(
        tmp / "run",
        filter=registry.validate_section("filter", {"name": "se3_dls", "figures": False}),
        markers=box_markers,
    )
    filt = run_filter(fctx, {"demos": demos.artefacts})
    return demos, filt


def test_box_markers_are_recorded_and_the_scene_varies(spread_run, box_markers):
    demos, _ = spread_run
    recs = demos.artefacts["recordings"]
    assert all(r.labels[-4:] == ["B1", "B2", "B3", "B4"] for r in recs)  # read back from the C3D files
    assert demos.summary["all_inserted"]
    nominal = T_W_R(TaskConfig())
    p_R = np.array([r.truth["T_W_R"][:3, 3] - nominal[:3, 3] for r in recs])
    yaw_R = np.array([np.degrees(so3_log(nominal[:3, :3].T @ r.truth["T_W_R"][:3, :3]))[2] for r in recs])
    assert np.all(np.abs(p_R[:, :2]) <= 0.1) and np.all(np.abs(yaw_R) <= 45) and np.all(p_R[:, 2] == 0)
    assert np.ptp(p_R[:, 0]) > 1e-3 and np.ptp(yaw_R) > 0.5  # the two trials differ
    # the box markers follow the box: at the start they sit at the layout points of the true {B0}
    X = box_markers.box_points()
    for r in recs:
        T_B0 = r.truth["T_W_B"][0]
        want = X @ T_B0[:3, :3].T + T_B0[:3, 3]
        np.testing.assert_allclose(r.truth["markers"][0, -4:], want, atol=1e-6)


def test_task_frames_recover_the_truth_with_a_calibrated_covariance(spread_run):
    demos, filt = spread_run
    recs = demos.artefacts["recordings"]
    frames = filt.artefacts["task_frames"]
    trajs = filt.artefacts["trajectories"]
    assert [f.names for f in frames] == [["B0", "R"]] * len(recs)
    for rec, fr, tr in zip(recs, frames, trajs):
        T_B0 = rec.truth["T_W_B"][0]
        err_p = fr.T_W[0][:3, 3] - T_B0[:3, 3]
        err_r = so3_log(T_B0[:3, :3].T @ fr.T_W[0][:3, :3])
        assert 1e3 * np.linalg.norm(err_p) < 0.1 and np.degrees(np.linalg.norm(err_r)) < 0.1
        # the error in {B0}'s own axes, against the reported covariance: a few sigma at most
        xi = np.r_[T_B0[:3, :3].T @ err_p, err_r]
        sd = np.sqrt(np.diag(fr.cov[0]))
        assert np.all(np.abs(xi) < 6 * sd), (xi, sd)
        assert np.all(sd[:3] < 1e-4) and np.all(sd[3:] < np.radians(0.05))
        # {B0} in {R} is the box start in the trial's receptacle frame
        bx, by, byaw = rec.truth["box_start_R"]
        np.testing.assert_allclose(fr.T[0][:2, 3], [bx, by], atol=1e-4)
        assert abs(np.degrees(np.arctan2(fr.T[0][1, 0], fr.T[0][0, 0]) - byaw)) < 0.1
        # the rest window ends before the fingers close on the box
        names = list(rec.truth["phase_names"])
        assert 1.0 < fr.window[0, 1] < rec.truth["phase_t1"][names.index("close")]
        # {R}: the filter's receptacle pose, the identity in {R}, near the truth
        np.testing.assert_allclose(fr.T_W[1], tr.T_W_R)
        np.testing.assert_allclose(fr.T[1], np.eye(4))
        assert 1e3 * np.linalg.norm(fr.T_W[1][:3, 3] - rec.truth["T_W_R"][:3, 3]) < 0.2
    s = filt.summary["task_frames"]
    assert s["B0"]["xy_range_mm"][0] > 1.0 and s["R"]["sigma_pos_um"] > 0


def test_tpgmm_regressor_stage_on_the_recovered_frames(spread_run, tmp_path):
    from lfd.stages.regressor import run_regressor

    demos, filt = spread_run

    def stage(name):
        ctx = stage_context(
            tmp_path / name,
            regressor=registry.validate_section("regressor", {"name": name, "figures": False}),
            task=TaskConfig(),
        )
        return run_regressor(ctx, {"filter": filt.artefacts})

    res, gmr = stage("tpgmm"), stage("gmr")
    ref = res.artefacts["reference"]
    assert ref.regressor == "tpgmm" and np.isfinite(ref.cov).all()
    # the reference's grasp is at the task's own box start (the query frames), seen from the box
    B0 = res.artefacts["gmm"]["query_frames"][0]
    bx, by, _ = TaskConfig().box_start
    np.testing.assert_allclose(B0[:2, 3], [bx, by])
    tr = [r.truth for r in demos.artefacts["recordings"]]
    t_close = np.mean([t["phase_t1"][list(t["phase_names"]).index("close")] for t in tr])
    k = int(np.searchsorted(ref.t, t_close))  # the fingers have closed on the box
    off_mm = [1e3 * np.linalg.norm((se3_inv(B0) @ np.r_[r.artefacts["reference"].p[k], 1.0])[:2]) for r in (res, gmr)]
    print(f"grasp off the box centre, mm: tpgmm {off_mm[0]:.2f}, gmr {off_mm[1]:.2f}")
    assert off_mm[0] < 5.0 and off_mm[1] > 2 * off_mm[0]


def test_no_spread_draws_nothing_and_keeps_the_cache_key():
    assert draw_situation((0.0, 0.0), (0.0, 0.0), situation_rng(0, 0)) is None
    layout = resolve_layout(None)
    task = TaskConfig()
    k0 = cache_key(SyntheticParams(), task, layout, 0)
    assert cache_key(SyntheticParams(), TaskConfig(held_spread=(0.0, 0.0)), layout, 0) == k0
    assert cache_key(SyntheticParams(), TaskConfig(held_spread=(0.01, 0.0)), layout, 0) != k0
    assert cache_key(SyntheticParams(), TaskConfig(fixed_spread=(0.01, 0.0)), layout, 0) != k0
    # the keys of demonstrations generated before the spreads moved from demos to the task
    assert k0 == "37081895e35f563d"
    spread = TaskConfig(held_spread=(0.01, 0.0), fixed_spread=(0.1, 5.0))
    assert cache_key(SyntheticParams(), spread, layout, 0) == "ddaca48da127bc90"
    assert (
        cache_key(SyntheticParams(), task, resolve_layout(MarkersConfig.model_validate(composed("markers", "box"))), 0)
        != k0
    )
    s = draw_situation((0.05, 30.0), (0.1, 45.0), situation_rng(0, 1))
    assert max(abs(v) for v in s.held[:2]) <= 0.05 and abs(s.held[2]) <= np.radians(30)
    assert max(abs(v) for v in s.fixed[:2]) <= 0.1 and abs(s.fixed[2]) <= np.radians(45)


def test_bad_box_markers_and_spreads_are_one_line_errors():
    with pytest.raises(ValueError, match="needs none or >= 3 box markers, got 2"):
        MarkersConfig(box={"B1": (0, 0, 0.05), "B2": (0.01, 0, 0.05)})
    with pytest.raises(ValueError, match="box markers are collinear"):
        MarkersConfig(box={"B1": (0, 0, 0.05), "B2": (0.01, 0, 0.05), "B3": (0.02, 0, 0.05)})
    with pytest.raises(ValueError, match="repeated: R1"):
        MarkersConfig(box={"R1": (0, 0, 0.05), "B2": (0.02, 0, 0.05), "B3": (0, 0.02, 0.05)})
    with pytest.raises(ValueError, match=r"held_spread=\[0.5, 30.0\]: expected"):
        TaskConfig(held_spread=(0.5, 30.0))
    with pytest.raises(ConfigError, match="task.fixed_spread"):
        registry.validate_section("task", {"name": "peg_in_hole", "fixed_spread": [0.1, 200]})
    # the demos keys of earlier releases: one line naming the task's key
    with pytest.raises(ConfigError, match=r"^config error: demos: box_spread moved to the task: give task.held_spread"):
        registry.validate_section("demos", {**SHORT, "box_spread": [0.05, 30]})
    with pytest.raises(ConfigError, match="box_offset moved to the task: give task.held_sigma"):
        registry.validate_section("demos", {**SHORT, "box_offset": 0.01})
    with pytest.raises(ConfigError, match="receptacle_spread moved to the task: give task.fixed_spread"):
        compose_checked(["demos.receptacle_spread=[0.1,45]"])


def test_a_box_that_never_rests_is_refused(spread_run, box_markers):
    import dataclasses

    from lfd.mocap.frames import task_frames

    demos, filt = spread_run
    rec = demos.artefacts["recordings"][0]
    Y = rec.markers.copy()
    cols = [rec.labels.index(n) for n in box_markers.box_names]
    Y[:, cols] += np.linspace(0, 0.2, len(Y))[:, None, None] * [1.0, 0.0, 0.0]  # sliding from the start
    moving = dataclasses.replace(rec, markers=Y)
    with pytest.raises(InputError, match="trial_00.*box is at rest for 0 frames"):
        task_frames(moving, filt.artefacts["trajectories"][0], box_markers)


@pytest.mark.slow
def test_cli_varying_frames_to_a_tpgmm_reference(lfd_cli, tmp_path):
    """The user's command line: box markers, spreads, regressor=tpgmm; the artefacts read back from the run."""
    import json
    import subprocess

    from lfd.artefacts import ArtefactStore
    from lfd.types import Reference, TaskFrames

    common = ["scale=smoke", "stages=[demos,filter,regressor]", f"cache_dir={tmp_path / 'cache'}"]
    run = tmp_path / "run"
    r = subprocess.run(
        [
            lfd_cli,
            "markers=box",
            "task.held_spread=[0.05,30]",
            "task.fixed_spread=[0.1,45]",
            "demos.n_trials=4",
            "regressor=tpgmm",
            f"run_dir={run}",
            f"hydra.run.dir={tmp_path / 'hydra'}",
            *common,
        ],
        cwd=tmp_path,
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert r.returncode == 0, r.stderr
    s = json.loads((run / "summary.json").read_text())
    assert s["regressor"]["name"] == "tpgmm" and s["regressor"]["frames"] == ["B0", "R"]
    assert s["filter"]["task_frames"]["B0"]["yaw_range_deg"] > 1.0
    store = ArtefactStore(run)
    frames = store.load("filter")["task_frames"]
    assert len(frames) == 4 and all(isinstance(f, TaskFrames) and f.names == ["B0", "R"] for f in frames)
    out = store.load("regressor")
    assert isinstance(out["reference"], Reference) and list(out["gmm"]["frames"]) == ["B0", "R"]
    # without box markers: one line naming what is missing, exit 2 (a config error)
    r = subprocess.run(
        [lfd_cli, "regressor=tpgmm", f"run_dir={tmp_path / 'run2'}", f"hydra.run.dir={tmp_path / 'hydra2'}", *common],
        cwd=tmp_path,
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert r.returncode == 2 and "Traceback" not in r.stderr
    assert (
        "config error: regressor.frames: B0 not among trial trial_00's "
        "task frames (R) (B0 needs markers on the box: markers=box)"
    ) in r.stderr
