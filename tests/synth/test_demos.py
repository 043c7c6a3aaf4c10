"""demos=synthetic: validation before simulation, cache, determinism, the stage result, pictures."""

from __future__ import annotations

import json

import numpy as np
import pytest

from lfd.errors import ConfigError
from tests.synth.conftest import SHORT, _discover, make_ctx, run_demos


@pytest.mark.parametrize(
    "override,match",
    [
        ("demos.n_trials=0", "demos.n_trials"),
        ("demos.marker_noise=-0.001", "demos.marker_noise"),
        ("ft_sensor.noise_force=-1", "ft_sensor.noise_force"),
        ("ft_sensor.rate_hz=0", "ft_sensor.rate_hz"),
        ("demos.dropout_frac=0.7", "demos.dropout_frac"),
        ("task.clearance=-0.001", "task.clearance"),
        ("+demos.stifness=3", "unknown key"),
    ],
)
def test_impossible_values_fail_config_validation(override, match):
    from lfd.composition import compose_checked

    _discover()
    with pytest.raises(ConfigError, match=match) as e:
        compose_checked(["demos=synthetic", override])
    assert "\n" not in str(e.value)


def test_default_config_composes_to_the_paper_setup():
    from lfd.composition import compose_checked

    _discover()
    cfg = compose_checked(["demos=synthetic"])
    assert cfg.demos.name == "synthetic" and cfg.demos.n_trials == 4 and cfg.demos.duration == 25.0
    assert cfg.demos.mocap_hz == 125 and cfg.ft_sensor.rate_hz == 1000 and cfg.task.clearance == 0.001


def test_unknown_marker_names_fail_before_anything_is_simulated(tmp_path, monkeypatch):
    import lfd.synth.demos as D

    def boom(*a, **k):
        raise AssertionError("simulated although the config is invalid")

    monkeypatch.setattr(D, "generate", boom)
    for demos in (
        {**SHORT, "occluded_markers": ["G1", "NOPE"]},
        {**SHORT, "swap_label": True, "swap_markers": ["G1", "X9"]},
    ):
        with pytest.raises(ConfigError, match="unknown marker name") as e:
            run_demos(make_ctx(tmp_path), demos)
        assert "\n" not in str(e.value)
    assert not (tmp_path / "cache").exists()


def test_a_sensor_rate_that_is_not_a_whole_multiple_of_the_mocap_rate_fails_before_simulating(tmp_path, monkeypatch):
    import lfd.synth.demos as D

    def boom(*a, **k):
        raise AssertionError("simulated although the rates do not fit a C3D")

    monkeypatch.setattr(D, "generate", boom)
    with pytest.raises(ConfigError, match=r"ft_sensor.rate_hz=1000 is not a whole multiple of demos.mocap_hz=120") as e:
        run_demos(make_ctx(tmp_path), {**SHORT, "mocap_hz": 120.0})
    assert "\n" not in str(e.value)


def test_stage_result_summary_and_artefacts(short_run):
    ctx, res = short_run
    s = res.summary
    for key in (
        "n_trials",
        "duration_s",
        "mocap_hz",
        "ft_hz",
        "dropout_frac",
        "all_inserted",
        "tau_z_peak_Nm",
        "files",
    ):
        assert key in s
    assert s["n_trials"] == 2 and s["duration_s"] == 10.0 and s["mocap_hz"] == 125.0 and s["ft_hz"] == 1000.0
    # the demonstration world's contacts are stiff: the measured penetration per pair is in the summary (the
    # pads' deepest on a box grasped turned by the person's perception error, a corner pressed into a pad)
    pen = s["penetration_by_pair_mm"]
    assert pen["held-fixed"] <= 0.1 and pen["pad-held"] <= 0.6 and pen["held-table"] > 0
    assert "1000 Hz" in s["ft_sensor"]["model"]
    assert s["all_inserted"] is True and len(s["tau_z_peak_Nm"]) == 2 and min(s["tau_z_peak_Nm"]) > 0.15
    assert 0.02 <= s["dropout_frac"] < 0.04
    json.dumps(s)  # plain python types only
    recs = res.artefacts["recordings"]
    assert len(recs) == 2 and [r.trial for r in recs] == ["trial_00", "trial_01"]
    for r, f in zip(recs, s["files"]):
        assert r.source == f and f.endswith(".c3d")
        assert {"t", "T_W_G", "T_W_R", "T_R_G", "d_G", "T_W_B"} <= set(r.truth)
        assert r.truth["T_W_G"].shape == (len(r.t), 4, 4) and r.markers.shape == (len(r.t), 10, 3)
        assert r.wrench.shape == (len(r.wrench_t), 6)
        assert bool(r.truth["inserted"])
    # the summary's tau_z comes from the recorded wrench during the twist
    from lfd.synth.demos import tau_z_peak

    assert s["tau_z_peak_Nm"][0] == pytest.approx(tau_z_peak(recs[0]), abs=1e-4)


def test_recordings_survive_the_artefact_store(short_run, tmp_path):
    from lfd.artefacts import ArtefactStore

    _, res = short_run
    store = ArtefactStore(tmp_path)
    store.save("demos", res.artefacts, config={}, config_hash="x")
    back = store.load("demos")["recordings"]
    for a, b in zip(res.artefacts["recordings"], back):
        assert np.array_equal(a.markers, b.markers, equal_nan=True) and np.array_equal(a.wrench, b.wrench)
        assert set(a.truth) == set(b.truth) and np.array_equal(a.truth["T_R_G"], b.truth["T_R_G"])


def test_second_call_reuses_the_cache_with_identical_recordings(short_run):
    ctx, first = short_run
    again = run_demos(ctx, SHORT)
    assert first.summary["cached"] is False and again.summary["cached"] is True
    assert again.summary["files"] == first.summary["files"]
    for a, b in zip(first.artefacts["recordings"], again.artefacts["recordings"]):
        assert np.array_equal(a.markers, b.markers, equal_nan=True) and np.array_equal(a.wrench, b.wrench)


def test_cache_key_changes_with_task_markers_and_seed(short_run, tmp_path):
    from lfd.synth.demos import SyntheticDemos
    from lfd.world.markers import MarkersConfig
    from lfd.world.task import TaskConfig

    ctx, res = short_run
    _discover()
    from lfd import registry

    demo = registry.build("demos", SHORT)
    base = demo.resolve(ctx)[3]
    assert str(base) == res.summary["folder"]
    other = [
        make_ctx(tmp_path, task=TaskConfig(clearance=0.0015)),
        make_ctx(tmp_path, seed=1),
        make_ctx(tmp_path, markers=MarkersConfig(finger_marker_offset=0.014)),
    ]
    keys = {demo.resolve(c)[4] for c in other} | {demo.resolve(ctx)[4]}
    assert len(keys) == 4
    # pictures and the output folder do not change the files, so not the key either
    assert registry.build("demos", {**SHORT, "plot": True}).resolve(ctx)[4] == demo.resolve(ctx)[4]
    assert isinstance(demo, SyntheticDemos)


def test_same_seed_identical_files_and_trials_independent_of_n_trials(tmp_path):
    a = run_demos(make_ctx(tmp_path), {**SHORT, "seed": 5, "output_dir": str(tmp_path / "a")})
    b = run_demos(make_ctx(tmp_path), {**SHORT, "seed": 5, "output_dir": str(tmp_path / "b")})
    run_demos(make_ctx(tmp_path), {**SHORT, "seed": 5, "n_trials": 1, "output_dir": str(tmp_path / "c")})
    d = run_demos(make_ctx(tmp_path), {**SHORT, "seed": 6, "n_trials": 1, "output_dir": str(tmp_path / "d")})
    for name in ("trial_00.c3d", "trial_00.truth.npz", "trial_01.c3d", "trial_01.truth.npz"):
        assert (tmp_path / "a" / name).read_bytes() == (tmp_path / "b" / name).read_bytes(), name
    assert (tmp_path / "a/trial_00.c3d").read_bytes() == (tmp_path / "c/trial_00.c3d").read_bytes()
    assert (tmp_path / "a/trial_00.c3d").read_bytes() != (tmp_path / "d/trial_00.c3d").read_bytes()
    assert a.summary["cached"] is b.summary["cached"] is False
    assert d.summary["all_inserted"]


def test_a_tampered_cache_is_regenerated(tmp_path):
    demos = {**SHORT, "n_trials": 1, "duration": 8.0}
    ctx = make_ctx(tmp_path)
    first = run_demos(ctx, demos)
    f = first.summary["files"][0]
    with open(f, "r+b") as fh:
        fh.seek(4000)
        fh.write(b"\x00\x01\x02\x03")
    again = run_demos(ctx, demos)
    assert again.summary["cached"] is False
    assert np.array_equal(
        first.artefacts["recordings"][0].markers, again.artefacts["recordings"][0].markers, equal_nan=True
    )


def test_pictures_plot_and_scene_render(tmp_path, caplog):
    res = run_demos(make_ctx(tmp_path), {**SHORT, "n_trials": 1, "duration": 8.0, "plot": True, "render": True})
    run = tmp_path / "run"
    assert "figures/demos_trial_00.png" in res.figures
    assert (run / "figures/demos_trial_00.png").stat().st_size > 10_000
    if "figures/demos_scene.png" in res.figures:
        import matplotlib.image as mpimg

        img = mpimg.imread(run / "figures/demos_scene.png")
        assert img.shape[0] == 480 and img.shape[1] == 2 * 640 and img[..., :3].std() > 0.05
    else:  # no offscreen GL on this machine: a logged warning, no failure
        assert "render skipped" in caplog.text


@pytest.mark.slow
def test_full_default_four_trials(tmp_path):
    """The default run: 4 trials of 25 s, all seated, each with a clear z-torque in the twist."""
    import time

    from lfd.composition import compose_checked

    _discover()
    cfg = compose_checked(["demos=synthetic"])
    demos = {**cfg.demos.model_dump(), "render": False, "plot": False}
    t0 = time.perf_counter()
    res = run_demos(make_ctx(tmp_path), demos)
    print(f"default 4 trials generated in {time.perf_counter() - t0:.1f} s")
    s = res.summary
    assert s["n_trials"] == 4 and s["duration_s"] == 25.0 and s["all_inserted"] is True
    assert all(t > 0.15 for t in s["tau_z_peak_Nm"])
    assert all(len(r.t) == 3125 and len(r.wrench_t) == 25000 for r in res.artefacts["recordings"])
