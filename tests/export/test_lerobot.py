"""lfd-export --format lerobot, read back by a reader that follows LeRobot's published v3.0 format
(meta/info.json's path templates and features, the episodes' index ranges into the data file, the
tasks table pandas writes), not by lfd's writer: the values are the filter's artefacts."""

from __future__ import annotations

import json
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pyarrow.parquet as pq
import pytest

from lfd.artefacts import ArtefactStore
from lfd.geometry.so3 import matrix_to_quat
from lfd.types import Placement, PoseTrajectory, Replay

FPS = 100
DEFAULT_FEATURES = {"timestamp", "frame_index", "episode_index", "index", "task_index"}


def _rot_z(a):
    c, s = np.cos(a), np.sin(a)
    R = np.zeros((len(a), 3, 3))
    R[:, 0, 0], R[:, 0, 1], R[:, 1, 0], R[:, 1, 1], R[:, 2, 2] = c, -s, s, c, 1
    return R @ np.diag([1.0, -1.0, -1.0])  # pointing down: rotation by pi about x, then yaw


def trajectory(k: int) -> PoseTrajectory:
    t = np.arange(0, 2.0 + 0.01 * k + 1e-9, 1 / FPS)
    n = len(t)
    valid = np.ones(n, bool)
    valid[10:15] = k != 1  # trial 1 has a gap the filter could not fill
    wt = np.arange(0, t[-1] + 1e-9, 1e-3)
    return PoseTrajectory(
        trial=f"trial_{k:02d}",
        t=t,
        p_R_G=np.column_stack([0.1 * t, 0.2 + k + 0 * t, 0.3 - 0.05 * t]),
        R_R_G=_rot_z(0.3 * t + k),
        d_G=np.linspace(0.085, 0.04, n),
        n_markers=np.full(n, 4),
        residual_rms=np.zeros(n),
        filled=np.zeros(n, bool),
        valid=valid,
        T_W_R=np.eye(4),
        wrench_t=wt,
        wrench=np.column_stack([np.sin(wt * (j + 1)) for j in range(6)]),
    )


@pytest.fixture(scope="module")
def run(tmp_path_factory) -> Path:
    root = tmp_path_factory.mktemp("run")
    store = ArtefactStore(root)
    store.save(
        "filter", {"trajectories": [trajectory(k) for k in range(3)], "task_frames": []}, config={}, config_hash="f1"
    )
    t = np.linspace(0, 1, 101)
    q = np.tile(np.array([0.0, 0.3, 0.0, 1.8, 0.0, 1.0, 0.0]), (2, len(t), 1)) + 0.1 * t[None, :, None]
    T_R_S = np.eye(4)
    T_R_S[:3, 3] = (-0.6, 0.0, 0.0)
    pl = Placement(
        bases=np.zeros((1, 3)),
        score=np.ones(1),
        feasible=np.ones(1, bool),
        best=np.zeros(3),
        T_R_S=T_R_S,
        t=t,
        q=q[0],
        qd=np.zeros((len(t), 7)),
        d=np.linspace(0.085, 0.05, len(t)),
        manipulability=np.ones(len(t)),
        err_pos=np.zeros(len(t)),
        err_rot=np.zeros(len(t)),
    )
    store.save("placement", {"placement": pl}, config={"robot": {}}, config_hash="p1")
    rep = Replay(
        t=t,
        q=q,
        tau=np.zeros_like(q),
        wrench=np.ones((2, len(t), 6)),
        box_pose=np.zeros((2, len(t), 7)),
        displacement=np.zeros((2, 3)),
        success=np.array([True, False]),
        interventions=np.zeros(2, int),
        penetration_mm=np.zeros(2),
    )
    store.save("replay", {"replay": rep}, config={}, config_hash="r1")
    return root


def read_lerobot_v3(root: Path) -> dict:
    """Episodes of a LeRobot v3.0 dataset as its documentation lays it out: {episode_index: {"task": str,
    column: array}}, checking what the format promises on the way."""
    info = json.loads((root / "meta/info.json").read_text())
    assert info["codebase_version"] == "v3.0"
    feats = info["features"]
    assert DEFAULT_FEATURES <= set(feats) and all({"dtype", "shape"} <= set(f) for f in feats.values())
    tasks_t = pq.read_table(root / "meta/tasks.parquet")
    index_cols = json.loads(tasks_t.schema.metadata[b"pandas"])["index_columns"]  # what pd.read_parquet indexes by
    assert index_cols == ["task"], index_cols
    tasks = dict(zip(tasks_t.column("task_index").to_pylist(), tasks_t.column("task").to_pylist()))
    episodes = pq.read_table(next((root / "meta/episodes").glob("chunk-*/file-*.parquet"))).to_pylist()
    assert len(episodes) == info["total_episodes"] and sum(e["length"] for e in episodes) == info["total_frames"]
    out, index = {}, 0
    for e in episodes:
        path = root / info["data_path"].format(chunk_index=e["data/chunk_index"], file_index=e["data/file_index"])
        data = pq.read_table(path)
        a, b = e["dataset_from_index"], e["dataset_to_index"]
        rows = {k: np.asarray(data.column(k).to_pylist())[a:b] for k in feats if feats[k]["dtype"] != "video"}
        for k, f in feats.items():
            assert rows[k].shape[1:] == (tuple(f["shape"]) if f["shape"] != [1] else ()), k
        assert b - a == e["length"] and np.all(rows["episode_index"] == e["episode_index"])
        np.testing.assert_array_equal(rows["frame_index"], np.arange(b - a))
        np.testing.assert_array_equal(rows["index"], index + np.arange(b - a))
        # LeRobot's check: timestamps on the fps clock (its tolerance 1e-4 s)
        np.testing.assert_allclose(rows["timestamp"], rows["frame_index"] / info["fps"], atol=1e-4)
        assert [tasks[i] for i in set(rows["task_index"].tolist())] == e["tasks"]
        out[e["episode_index"]] = {
            "task": e["tasks"][0],
            "source": e["lfd/source"],
            "success": e["lfd/success"],
            **rows,
        }
        index = b
    stats = json.loads((root / "meta/stats.json").read_text())
    for k in ("observation.state", "observation.environment_state", "action"):
        allv = np.concatenate([ep[k] for ep in out.values()])
        np.testing.assert_allclose(stats[k]["mean"], allv.mean(0), rtol=1e-5, atol=1e-6)
        assert stats[k]["count"] == [len(allv)]
    return out


def test_demonstrations_and_replays_as_a_lerobot_v3_dataset(run, tmp_path, capsys):
    from lfd.export.cli import main

    def export(*args):  # the command in this process (its own process is tested in test_export.py)
        code = main([str(a) for a in args])
        return SimpleNamespace(returncode=code, stderr=capsys.readouterr().err)

    out = tmp_path / "ds"
    r = export(run, "--format", "lerobot", "--out", out, "--replays")
    assert r.returncode == 0, r.stderr
    eps = read_lerobot_v3(out)
    assert len(eps) == 5 and [e["source"] for e in eps.values()][:3] == [
        "demonstration trial_00",
        "demonstration trial_01",
        "demonstration trial_02",
    ]
    for k in range(3):
        tr, e = trajectory(k), eps[k]
        assert "demonstration" in e["task"] and len(e["timestamp"]) == len(tr.t)
        st = e["observation.state"]
        np.testing.assert_allclose(st[:, :3], tr.p_R_G, atol=1e-6)
        q = matrix_to_quat(tr.R_R_G)
        np.testing.assert_allclose(np.abs(np.sum(st[:, 3:7] * q, 1)), 1, atol=1e-5)  # the same rotation
        np.testing.assert_allclose(st[:, 7], tr.d_G, atol=1e-7)
        w = np.column_stack([np.interp(tr.t, tr.wrench_t, tr.wrench[:, j]) for j in range(6)])
        np.testing.assert_allclose(e["observation.environment_state"], w, atol=1e-6)
        np.testing.assert_array_equal(e["action"][:-1], st[1:])
        assert e["pose_valid"].all() == (k != 1) and e["pose_valid"].sum() >= len(tr.t) - 5
    rep = [eps[3], eps[4]]
    assert all("replay" in e["task"] for e in rep) and [e["success"] for e in rep] == [True, False]
    assert len(rep[0]["timestamp"]) == FPS + 1 and np.all(np.isfinite(rep[0]["observation.state"]))
    np.testing.assert_allclose(np.linalg.norm(rep[0]["observation.state"][:, 3:7], axis=1), 1, atol=1e-6)
    # without --replays only the demonstrations; an existing folder not of lfd-export is never replaced
    r = export(run, "--format", "lerobot", "--out", tmp_path / "demos_only")
    assert r.returncode == 0 and len(read_lerobot_v3(tmp_path / "demos_only")) == 3
    r = export(run, "--format", "lerobot", "--out", out)
    assert r.returncode == 2 and "--force" in r.stderr
    assert export(run, "--format", "lerobot", "--out", out, "--force").returncode == 0
    (tmp_path / "mine").mkdir()
    r = export(run, "--format", "lerobot", "--out", tmp_path / "mine", "--force")
    assert r.returncode == 2 and r.stderr.count("\n") == 1 and "not written by lfd-export" in r.stderr
