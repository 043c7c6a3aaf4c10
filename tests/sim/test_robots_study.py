"""``python -m lfd.analysis.robots_study``: calibration methods over robot draws, from a run folder."""
import json
import subprocess
import sys

import pytest

from lfd.artefacts import ArtefactStore
from lfd.kinematics.robot import RobotConfig
from lfd.testing.replay import scripted_task
from lfd.world.task import TaskConfig


def study(*args, cwd=None) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "lfd.analysis.robots_study", *map(str, args)], cwd=cwd,
                          capture_output=True, text=True, timeout=300)


@pytest.mark.slow
def test_study_replays_each_method_on_each_robot(tmp_path):
    placement, _ = scripted_task(TaskConfig(), RobotConfig(), time_scale=0.5, rate=50.0)
    cfg = {"replay": {"settle_s": 0.5}}
    ArtefactStore(tmp_path).save("placement", {"placement": placement}, config=cfg, config_hash="p0")
    ArtefactStore(tmp_path).save("calibration", {}, config=cfg, config_hash="c0")
    r = study(tmp_path, 2, 1, 0.2)
    assert r.returncode == 0, r.stderr[-2000:]
    assert "RuntimeWarning" not in r.stderr
    out = json.loads(r.stdout.strip().splitlines()[-1])
    assert set(out["per_robot"]) == {"0", "1"} and out["trials_per_method"] == 2
    for row in out["per_robot"].values():
        assert set(row) == {"joint_offsets", "none"} and all(v in (0, 1) for v in row.values())
    assert out["total"] == {m: sum(row[m] for row in out["per_robot"].values()) for m in ("joint_offsets", "none")}


def test_study_refuses_a_folder_without_a_run(tmp_path):
    r = study(tmp_path / "missing")
    assert r.returncode == 2 and r.stderr.strip().count("\n") == 0 and "missing: not a folder" in r.stderr
    r = study(tmp_path)
    assert r.returncode == 2 and r.stderr.strip().count("\n") == 0
    assert "no finished 'placement' stage" in r.stderr and "RuntimeWarning" not in r.stderr
