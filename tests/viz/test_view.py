"""lfd-view: clips rebuilt from a run, offscreen frames, video, the viewer loop, one-line errors."""

import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from lfd.artefacts import ArtefactStore
from lfd.viz import offscreen, player, timeline, view
from lfd.viz.clips import Clip, ViewError, demo_clip, replay_clip
from tests.conftest import ROOT

# The smoke experiment cut down further (one candidate base at the one smoke picks, one replay
# trial): about 25 s for the whole pipeline. (8 s demonstrations, once used here, are too hurried
# for any base of the smoke grid since the demonstrator perceives the box with its own error.)
SMALL_RUN = [
    "+experiment=smoke",
    "base_optimiser.nx=1",
    "base_optimiser.ny=1",
    "base_optimiser.x_range=[-0.01,0.01]",
    "base_optimiser.y_range=[0.59,0.61]",
    "replay.n_trials=1",
]


@pytest.fixture(scope="session")
def small_run(tmp_path_factory, worker_id):
    """One run for the session, shared by the xdist workers (the first one makes it, under a file lock)."""
    from filelock import FileLock  # a dependency of torch

    root = tmp_path_factory.getbasetemp()
    if worker_id != "master":
        root = root.parent  # the folder all workers of this session share
    tmp = root / "viz_small_run"
    with FileLock(str(root / "viz_small_run.lock")):
        if not (tmp / "run" / "summary.json").is_file():
            exe = Path(sys.executable).with_name("lfd")
            r = subprocess.run(
                [
                    str(exe),
                    *SMALL_RUN,
                    f"run_dir={tmp / 'run'}",
                    f"cache_dir={tmp / 'cache'}",
                    "progress=false",
                    f"hydra.run.dir={tmp / 'hydra'}",
                ],
                cwd=ROOT,
                capture_output=True,
                text=True,
                timeout=300,
            )
            assert r.returncode == 0, r.stderr[-3000:]
    return tmp / "run"


def _frames(out: Path):
    from PIL import Image

    files = sorted(out.glob("frame_*.png"))
    return files, [np.asarray(Image.open(f).convert("RGB"), dtype=float) for f in files]


def _assert_moving(imgs, min_diff=0.5):
    for a, b in zip(imgs, imgs[1:]):
        assert np.abs(a - b).mean() > min_diff, "consecutive frames are (nearly) identical"


# -- rendering from a real run -----------------------------------------------------------------------------


@pytest.mark.slow
def test_replay_renders_frames_of_the_right_size_that_change(small_run, tmp_path, capsys):
    out = tmp_path / "rep"
    rc = view.main(
        [
            str(small_run),
            "--out",
            str(out),
            "--fps",
            "1",
            "--speed",
            "2",
            "--start",
            "0",
            "--max-frames",
            "3",
            "--width",
            "160",
            "--height",
            "120",
        ]
    )
    assert rc == 0
    files, imgs = _frames(out)
    assert [f.name for f in files] == ["frame_00000.png", "frame_00001.png", "frame_00002.png"]
    assert all(im.shape == (120, 160, 3) for im in imgs)
    _assert_moving(imgs)  # t = 0, 2, 4 s: the arm reaches for the box and carries on
    assert str(out) in capsys.readouterr().out


@pytest.mark.slow
def test_demo_renders_into_the_default_folder_and_writes_a_video(small_run, capsys, monkeypatch):
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    monkeypatch.setattr(offscreen, "ffmpeg_exe", lambda: None)  # the GIF fallback, whatever is installed
    rc = view.main(
        [
            str(small_run),
            "--what",
            "demo",
            "--trial",
            "1",
            "--fps",
            "1",
            "--speed",
            "2.5",
            "--max-frames",
            "3",
            "--width",
            "200",
            "--height",
            "150",
            "--video",
        ]
    )
    assert rc == 0
    out = small_run / "view" / "demo_1"
    files, imgs = _frames(out)
    assert len(files) == 3 and all(im.shape == (150, 200, 3) for im in imgs)
    _assert_moving(imgs)  # t = 0, 2.5, 5 s: rest, lift, insert
    from PIL import Image

    with Image.open(out / "demo_1.gif") as gif:
        assert gif.n_frames == 3 and gif.size == (200, 150)
    printed = capsys.readouterr().out
    assert "no ffmpeg" in printed and str(out) in printed


@pytest.mark.slow
def test_replay_clip_puts_the_robot_where_the_replay_simulated_it(small_run):
    import mujoco

    from lfd.kinematics.robot import RobotModel, robot_config
    from lfd.world.scene import T_W_R
    from lfd.world.task import task_config

    store = ArtefactStore(small_run)
    rep, cal = store.load("replay")["replay"], store.load("calibration")["calibration"]
    cfg = store.manifest("replay")["config"]
    task = task_config(cfg["task"])
    clip = replay_clip(small_run, 0)
    assert clip.qpos.shape[0] == len(rep.t)
    T_W_S = T_W_R(task) @ cal.T_R_S_true
    m, d = clip.model, mujoco.MjData(clip.model)
    fk = RobotModel(robot_config(cfg["robot"])).fk(rep.q[0]).detach().numpy()
    for k in (0, len(rep.t) // 2, len(rep.t) - 1):
        d.qpos[:] = clip.qpos[k]
        mujoco.mj_kinematics(m, d)
        T_tool = T_W_S @ fk[k]
        np.testing.assert_allclose(d.site_xpos[m.site("rgrip_G").id], T_tool[:3, 3], atol=1e-5)
        np.testing.assert_allclose(d.site_xmat[m.site("rgrip_G").id].reshape(3, 3), T_tool[:3, :3], atol=1e-5)
        p_box = T_W_R(task) @ np.r_[rep.box_pose[0, k, :3], 1.0]
        np.testing.assert_allclose(d.xpos[m.body("box").id], p_box[:3], atol=1e-9)


@pytest.mark.slow
def test_demo_clip_follows_the_truth_and_the_filter_without_it(small_run, tmp_path):
    import mujoco

    rec = ArtefactStore(small_run).load("demos")["recordings"][0]
    clip = demo_clip(small_run, 0)
    m, d = clip.model, mujoco.MjData(clip.model)
    ks = np.linspace(0, len(clip.t) - 1, 7).astype(int)
    for k in ks:
        d.qpos[:] = clip.qpos[k]
        mujoco.mj_kinematics(m, d)
        np.testing.assert_allclose(d.site_xpos[m.site("gripper_G").id], rec.truth["T_W_G"][k, :3, 3], atol=1e-9)
        np.testing.assert_allclose(
            d.site_xmat[m.site("gripper_G").id].reshape(3, 3), rec.truth["T_W_G"][k, :3, :3], atol=1e-9
        )
        np.testing.assert_allclose(d.xpos[m.body("box").id], rec.truth["T_W_B"][k, :3, 3], atol=1e-9)
        pads = [d.geom_xpos[m.geom(f"gripper_pad{i}").id] for i in (1, 2)]
        inner = np.linalg.norm(pads[0] - pads[1]) - m.geom("gripper_pad1").size[0] * 2
        assert inner == pytest.approx(rec.truth["d_G"][k], abs=1e-6)

    # the same run without ground truth: the filtered pose through {R}, the box from the grasp
    src, dst = ArtefactStore(small_run), ArtefactStore(tmp_path / "captures")
    for stage in ("demos", "filter"):
        man, arts = src.manifest(stage), src.load(stage)
        if stage == "demos":
            for r in arts["recordings"]:
                r.truth = {}
        dst.save(stage, arts, config=man["config"], config_hash=man["config_hash"])
    est = demo_clip(tmp_path / "captures", 0)
    assert "filtered" in est.title and any("box estimated" in n for n in est.notes)
    held = rec.truth["d_G"] < 0.054
    for k in ks:
        d.qpos[:] = est.qpos[k]
        mujoco.mj_kinematics(m, d)
        assert np.linalg.norm(d.site_xpos[m.site("gripper_G").id] - rec.truth["T_W_G"][k, :3, 3]) < 2e-3
        if held[k]:
            assert np.linalg.norm(d.xpos[m.body("box").id] - rec.truth["T_W_B"][k, :3, 3]) < 6e-3


# -- errors: one line, exit 2 --------------------------------------------------------------------------------


def _fake_run(tmp_path, *, replay_trials=None, recordings=None):
    from lfd.types import MarkerRecording, Replay

    store = ArtefactStore(tmp_path)
    (tmp_path / "artefacts").mkdir(parents=True, exist_ok=True)
    if replay_trials is not None:
        n, T = replay_trials, 5
        z = lambda *s: np.zeros(s)  # noqa: E731
        store.save(
            "replay",
            {
                "replay": Replay(
                    t=np.arange(T) * 0.1,
                    q=z(n, T, 7),
                    tau=z(n, T, 7),
                    wrench=z(n, T, 6),
                    box_pose=np.tile([0, 0, 0, 1.0, 0, 0, 0], (n, T, 1)),
                    displacement=z(n, 3),
                    success=np.zeros(n, bool),
                    interventions=np.zeros(n, np.int64),
                    penetration_mm=z(n),
                )
            },
            config={},
            config_hash="0" * 16,
        )
    if recordings is not None:
        recs = [
            MarkerRecording(trial=f"t{i}", t=np.arange(3.0), labels=["a"], markers=np.zeros((3, 1, 3)))
            for i in range(recordings)
        ]
        store.save("demos", {"recordings": recs}, config={}, config_hash="1" * 16)
    return tmp_path


def _run_cli(*args):
    return subprocess.run(
        [sys.executable, "-m", "lfd.viz.view", *map(str, args)], cwd=ROOT, capture_output=True, text=True, timeout=120
    )


def test_missing_run_directory_is_one_line_exit_2(tmp_path):
    r = _run_cli(tmp_path / "nope")
    assert r.returncode == 2
    assert r.stderr.strip() == f"lfd-view: {tmp_path / 'nope'}: no such run directory"


def test_folder_that_is_not_a_run(tmp_path, capsys):
    assert view.main([str(tmp_path)]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and "not a run directory" in err and str(tmp_path) in err


def test_missing_stage_names_the_path_and_what_exists(tmp_path, capsys):
    run = _fake_run(tmp_path, recordings=2)
    assert view.main([str(run), "--what", "replay"]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0
    assert str(run / "artefacts" / "replay") in err and "finished stages here: demos" in err and "--what demo" in err


def test_trial_out_of_range_names_the_value_and_the_count(tmp_path, capsys):
    run = _fake_run(tmp_path, replay_trials=3, recordings=2)
    assert view.main([str(run), "--trial", "3"]) == 2
    err = capsys.readouterr().err.strip()
    assert "--trial 3: out of range" in err and "holds 3 replay trials (0..2)" in err and err.count("\n") == 0
    assert view.main([str(run), "--what", "demo", "--trial", "-1"]) == 2
    assert "holds 2 demonstration trials (0..1)" in capsys.readouterr().err


def test_bad_option_values_exit_2(tmp_path):
    r = _run_cli(tmp_path, "--fps", "0")
    assert r.returncode == 2 and "--fps" in r.stderr


# -- pieces without a run --------------------------------------------------------------------------------


def _slider_clip(n=50):
    import mujoco

    m = mujoco.MjModel.from_xml_string(
        "<mujoco><worldbody><camera name='cam' pos='0 -1 0.3' xyaxes='1 0 0 0 0 1'/><body><joint name='x' type='slide' "
        "axis='1 0 0'/><geom type='box' size='.05 .05 .05'/></body></worldbody></mujoco>"
    )
    t = np.linspace(0.0, 1.0, n)
    return Clip(
        "demo",
        0,
        "slider",
        m,
        t,
        t[:, None] * 0.5,
        {"lookat": np.zeros(3), "distance": 1.0, "azimuth": 90.0, "elevation": -20.0},
        [],
        "slider",
    )


def test_frame_times_and_nearest_samples():
    t = np.linspace(-0.3, 10.0, 1031)
    ft = timeline.frame_times(t, fps=30, speed=2.0, start=1.0, end=2.0)
    np.testing.assert_allclose(ft, 1.0 + np.arange(16) * 2 / 30)
    assert len(timeline.frame_times(t, 5, 1.0, max_frames=3)) == 3
    i = timeline.nearest(t, np.array([-5.0, 0.004, 0.006, 99.0]))
    assert list(i) == [0, 30, 31, 1030]
    with pytest.raises(ViewError, match="--start 20: nothing to show"):
        timeline.frame_times(t, 30, 1.0, start=20.0)


def test_viewer_loop_sets_the_recorded_positions_and_stops_with_the_window():
    class Handle:
        def __init__(self, m, d):
            import mujoco

            self.d, self.cam, self.left, self.seen = d, mujoco.MjvCamera(), 40, []

        def __enter__(self):
            return self

        def __exit__(self, *a):
            return False

        def lock(self):
            import contextlib

            return contextlib.nullcontext()

        def is_running(self):
            self.left -= 1
            return self.left > 0

        def sync(self):
            self.seen.append(float(self.d.qpos[0]))

    class FakeViewer:
        handle = None

        @classmethod
        def launch_passive(cls, m, d, key_callback=None, **kw):
            cls.handle = Handle(m, d)
            return cls.handle

    clip = _slider_clip()
    shown = player.play(clip, speed=10.0, refresh_hz=200.0, viewer=FakeViewer)
    seen = np.array(FakeViewer.handle.seen)
    assert shown == len(seen) == 39
    assert np.all(np.isin(seen, clip.qpos[:, 0]))  # every frame is a recorded sample
    assert len(np.unique(seen)) > 3  # and it moves: 10x real time through a 1 s clip
    assert FakeViewer.handle.cam.distance == pytest.approx(1.0)


def test_main_picks_the_viewer_with_a_display_and_files_without(monkeypatch, tmp_path):
    calls = []
    monkeypatch.setattr(view, "load_clip", lambda *a: _slider_clip())
    monkeypatch.setattr(view, "play", lambda clip, **kw: calls.append(("play", kw["speed"])) or 1)
    monkeypatch.setattr(view, "render_clip", lambda clip, out, **kw: calls.append(("render", out)) or ([], "egl"))
    monkeypatch.setenv("DISPLAY", ":0")
    assert view.main([str(tmp_path), "--speed", "3"]) == 0
    assert view.main([str(tmp_path), "--out", str(tmp_path / "o")]) == 0
    monkeypatch.delenv("DISPLAY")
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    assert view.main([str(tmp_path)]) == 0
    assert calls == [("play", 3.0), ("render", tmp_path / "o"), ("render", tmp_path / "view" / "replay_0")]


def test_offscreen_frames_and_mp4_when_ffmpeg_exists(tmp_path):
    clip = _slider_clip(20)
    frames, backend = offscreen.render_clip(
        clip, tmp_path / "f", fps=4, width=96, height=64, camera="cam", progress=False
    )
    assert backend in ("egl", "osmesa") and len(frames) == 5 and all(f.is_file() for f in frames)
    _assert_moving(_frames(tmp_path / "f")[1], min_diff=0.05)
    if offscreen.ffmpeg_exe() is None:
        pytest.skip("no ffmpeg here: the MP4 path is not exercised (the GIF fallback is)")
    path, note = offscreen.make_video(frames, tmp_path / "f" / "clip", fps=4)
    assert path.suffix == ".mp4" and path.stat().st_size > 0 and "video" in note


@pytest.mark.skipif(not shutil.which("xvfb-run"), reason="no xvfb-run: the real viewer needs an X display")
def test_real_viewer_under_xvfb_plays_to_the_end(small_run):
    import os

    env = {k: v for k, v in os.environ.items() if k not in ("MUJOCO_GL", "PYOPENGL_PLATFORM")}  # GLFW's own GL
    r = subprocess.run(
        [
            "xvfb-run",
            "-a",
            sys.executable,
            "-m",
            "lfd.viz.view",
            str(small_run),
            "--what",
            "demo",
            "--once",
            "--speed",
            "20",
        ],
        cwd=ROOT,
        env=env,
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert r.returncode == 0, r.stderr[-2000:]
    assert "showed" in r.stdout and "rendering offscreen instead" not in r.stderr


def test_a_failing_gl_backend_falls_back_and_none_working_is_one_line_exit_1(tmp_path, monkeypatch, capsys):
    from lfd.viz import render

    clip = _slider_clip(8)
    # an unusable MUJOCO_GL value makes the child fail at `import mujoco`, as a missing library does
    monkeypatch.setattr(render, "BACKENDS", ("bogus", "egl", "osmesa"))
    frames, backend = offscreen.render_clip(
        clip, tmp_path / "a", fps=8, width=64, height=48, progress=False, prefer="bogus"
    )
    assert backend in ("egl", "osmesa") and len(frames) == 9  # 0 .. 1 s at 8 fps
    monkeypatch.setattr(render, "BACKENDS", ("bogus", "worse"))
    with pytest.raises(render.RenderError, match=r"bogus: .*MUJOCO_GL.*; worse: .*libosmesa6"):
        offscreen.render_clip(clip, tmp_path / "b", fps=8, width=64, height=48, progress=False)
    assert not list((tmp_path / "b").glob("frame_*.png"))
    monkeypatch.setattr(view, "load_clip", lambda *a: clip)
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    assert view.main([str(tmp_path), "--out", str(tmp_path / "c")]) == 1
    err = capsys.readouterr().err.strip()
    assert err.startswith("lfd-view: no offscreen GL backend worked") and err.count("\n") == 0
