"""``python -m lfd.studies.robots_study``: calibration methods over robot draws, from a run folder."""

import json
import subprocess
import sys

import pytest

from lfd.analysis.proportions import mcnemar_exact, wilson_interval
from lfd.artefacts import ArtefactStore
from lfd.kinematics.robot import robot_config
from lfd.testing.replay import scripted_task
from lfd.world.task import TaskConfig


def study(*args, cwd=None) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "lfd.studies.robots_study", *map(str, args)],
        cwd=cwd,
        capture_output=True,
        text=True,
        timeout=300,
    )


@pytest.mark.slow
def test_study_replays_each_method_on_each_robot(tmp_path):
    placement, _ = scripted_task(TaskConfig(), robot_config(), time_scale=0.5, rate=50.0)
    cfg = {"replay": {"settle_s": 0.5}}
    ArtefactStore(tmp_path).save("placement", {"placement": placement}, config=cfg, config_hash="p0")
    ArtefactStore(tmp_path).save("calibration", {}, config=cfg, config_hash="c0")
    r = study(tmp_path, 2, 2, 0.2, "--out", tmp_path / "study.json")
    assert r.returncode == 0, r.stderr[-2000:]
    assert "RuntimeWarning" not in r.stderr
    out = json.loads(r.stdout.strip().splitlines()[-1])
    assert json.loads((tmp_path / "study.json").read_text()) == out
    assert set(out["per_robot"]) == {"0", "1"} and out["trials_per_method"] == 4
    methods = ("joint_offsets", "none")
    # the paired design: every robot and method ran the same two displaced trials
    disp = out["per_robot"]["0"]["none"]["displacement"]
    assert len(disp) == 2 and disp[0] != disp[1]
    for row in out["per_robot"].values():
        assert set(row) == set(methods)
        for m in methods:
            assert row[m]["displacement"] == disp and len(row[m]["success"]) == 2
            assert all(0 <= e < 50 for e in row[m]["tool_grasp_mm"])  # the true tool near the planned one
    assert out["total"] == {m: sum(sum(row[m]["success"]) for row in out["per_robot"].values()) for m in methods}
    for m in methods:
        k = out["methods"][m]["successes"]
        assert out["methods"][m]["ci95"] == list(wilson_interval(k, 4))
    (p,) = out["paired"]
    assert p["a_only"] + p["b_only"] + p["both"] + p["neither"] == 4
    assert p["mcnemar_p"] == mcnemar_exact(p["a_only"], p["b_only"])
    # recalibration puts the tool nearer the plan on every robot
    assert p["tool_grasp_mm_difference"]["mean"] < 0 and p["tool_grasp_mm_difference"]["n_robots"] == 2


def test_study_refuses_a_folder_without_a_run(tmp_path):
    r = study(tmp_path / "missing")
    assert r.returncode == 2 and r.stderr.strip().count("\n") == 0 and "missing: not a folder" in r.stderr
    r = study(tmp_path)
    assert r.returncode == 2 and r.stderr.strip().count("\n") == 0
    assert "no finished 'placement' stage" in r.stderr and "RuntimeWarning" not in r.stderr


def test_study_refuses_a_bad_replay_override_in_one_line(tmp_path):
    placement, _ = scripted_task(TaskConfig(), robot_config(), time_scale=0.5, rate=50.0)
    ArtefactStore(tmp_path).save("placement", {"placement": placement}, config={}, config_hash="p0")
    for args, words in (
        (["--replay", "held_nominal=middle"], ["replay.held_nominal", "middle", "'seat'"]),
        (["--replay", "held_nominal"], ["expected KEY=VALUE"]),
        (["--replay", "box_nominal=grasp"], ["replay.box_nominal was renamed replay.held_nominal (issue 29)"]),
        (["--replay", "perception=mocap"], ["replay.perception=mocap", "expected the plain blind replay"]),
        (["--methods", "none"], ["two or more distinct calibration methods"]),
    ):
        r = study(tmp_path, 1, 1, *args)
        assert r.returncode == 2 and r.stderr.strip().count("\n") == 0, r.stderr
        assert all(w in r.stderr for w in words), r.stderr
