"""``lfd-export --format lerobot``: the filtered demonstrations as a LeRobot dataset (format v3.0).

One episode per demonstration (and, with ``replays``, one per replay trial), on one frame clock
(``fps``: the mocap rate), in the published v3.0 layout, written with pyarrow alone:

    meta/info.json                           codebase_version "v3.0", fps, features, path templates
    meta/stats.json                          min, max, mean, std, count of every numeric feature
    meta/tasks.parquet                       task (the index, as pandas writes it) -> task_index
    meta/episodes/chunk-000/file-000.parquet one row per episode: episode_index, tasks, length,
                                             data/chunk_index, data/file_index, dataset_from_index,
                                             dataset_to_index, meta/episodes/..., stats/<feature>/<stat>
    data/chunk-000/file-000.parquet          one row per frame: the features, timestamp, frame_index,
                                             episode_index, index, task_index
    meta/lfd_export.json                     lfd-export's mark (run, stage hashes, units); LeRobot
                                             reads past it

Features (float32; frames {G} and {R} as in docs/concepts.md):
    observation.state   (8,) gripper pose in {R}: x, y, z (m), qw, qx, qy, qz; finger distance (m)
    observation.environment_state (6,) the wrench on {R}, in {R}: Fx, Fy, Fz (N), Mx, My, Mz (N*m), the
                        F/T sensor's samples interpolated onto the frame clock (LeRobot's name for a
                        non-image observation of the world: state-only policies such as diffusion
                        and ACT require one)
    action              (8,) the next frame's observation.state (the last frame repeats its own): the
                        pose and opening the demonstrator moved to, what a policy imitates
    pose_valid          (1,) bool: False where the filter found no pose (a gap too long to fill); not an
                        observation (no "observation." prefix), so a policy does not take it as input
A replay episode's state is the tool pose {E} in {R} by the nominal model's forward kinematics of
its joints at the chosen base, with the commanded finger distance; its task says so.
"""

from __future__ import annotations

import json
import os
import shutil
import tempfile
from pathlib import Path

import numpy as np

from lfd.artefacts import ArtefactStore
from lfd.errors import InputError
from lfd.export.writers import _put_in_place, _umask, check_target
from lfd.geometry.so3 import matrix_to_quat

CODEBASE_VERSION = "v3.0"
MARK_FILE = "meta/lfd_export.json"
DATA_PATH = "data/chunk-{chunk_index:03d}/file-{file_index:03d}.parquet"
EPISODES_PATH = "meta/episodes/chunk-000/file-000.parquet"
TASKS_PATH = "meta/tasks.parquet"
STATE_NAMES = ["x", "y", "z", "qw", "qx", "qy", "qz", "finger_distance"]
WRENCH_NAMES = ["Fx", "Fy", "Fz", "Mx", "My", "Mz"]
FEATURES = {
    "observation.state": {"dtype": "float32", "shape": [8], "names": STATE_NAMES},
    "observation.environment_state": {"dtype": "float32", "shape": [6], "names": WRENCH_NAMES},
    "action": {"dtype": "float32", "shape": [8], "names": STATE_NAMES},
    "pose_valid": {"dtype": "bool", "shape": [1], "names": None},
    # LeRobot's own columns (its DEFAULT_FEATURES)
    "timestamp": {"dtype": "float32", "shape": [1], "names": None},
    "frame_index": {"dtype": "int64", "shape": [1], "names": None},
    "episode_index": {"dtype": "int64", "shape": [1], "names": None},
    "index": {"dtype": "int64", "shape": [1], "names": None},
    "task_index": {"dtype": "int64", "shape": [1], "names": None},
}
NUMERIC = ("observation.state", "observation.environment_state", "action")
DEMO_TASK = "insert the box into the receptacle (human demonstration, lfd)"
REPLAY_TASK = "insert the box into the receptacle (robot replay in simulation, lfd)"


def _on_clock(t_src, x, t):
    """``x`` (len(t_src), ...) linearly interpolated onto ``t`` (held at the ends)."""
    x = np.asarray(x, float).reshape(len(t_src), -1)
    return np.stack([np.interp(t, t_src, x[:, j]) for j in range(x.shape[1])], 1)


def _continuous(q: np.ndarray) -> np.ndarray:
    """Quaternions (N, 4) with the sign flipped where needed so neighbours lie in one hemisphere."""
    s = np.ones(len(q))
    for i in range(1, len(q)):
        s[i] = s[i - 1] * (1 if np.dot(q[i], q[i - 1]) >= 0 else -1)
    return q * s[:, None]


def _state(t_src, p, R, d, t) -> np.ndarray:
    quat = _on_clock(t_src, _continuous(matrix_to_quat(R)), t)
    quat /= np.linalg.norm(quat, axis=1, keepdims=True)
    return np.column_stack([_on_clock(t_src, p, t), quat, np.interp(t, t_src, d)])


def _frames(t0: float, t1: float, fps: int) -> np.ndarray:
    return t0 + np.arange(int(np.floor((t1 - t0) * fps + 1e-9)) + 1) / fps


def demo_episodes(store: ArtefactStore, fps: int | None) -> tuple[list[dict], int]:
    if store.manifest("filter") is None:
        raise InputError(
            f"{store.root}: no finished filter stage; --format lerobot writes the filtered "
            "demonstrations (run lfd with stages including filter)"
        )
    trajs = store.load("filter")["trajectories"]
    if fps is None:
        fps = int(round(1.0 / float(np.median(np.diff(trajs[0].t)))))
    out = []
    for tr in trajs:
        t = _frames(tr.t[0], tr.t[-1], fps)
        wrench = np.zeros((len(t), 6)) if tr.wrench is None else _on_clock(tr.wrench_t, tr.wrench, t)
        valid = np.interp(t, tr.t, np.asarray(tr.valid, float)) > 0.999
        out.append(
            {
                "t": t - t[0],
                "state": _state(tr.t, tr.p_R_G, tr.R_R_G, tr.d_G, t),
                "wrench": wrench,
                "valid": valid,
                "task": DEMO_TASK,
                "source": f"demonstration {tr.trial}",
                "success": True,
            }
        )
    return out, fps


def replay_episodes(store: ArtefactStore, fps: int) -> list[dict]:
    from lfd.kinematics.robot import load_robot

    if store.manifest("replay") is None or store.manifest("placement") is None:
        raise InputError(f"{store.root}: --replays needs finished placement and replay stages")
    rep, plan = store.load("replay")["replay"], store.load("placement")["placement"]
    robot = load_robot((store.manifest("placement").get("config") or {}).get("robot"))
    t = _frames(rep.t[0], rep.t[-1], fps)
    n, T = rep.q.shape[:2]
    T_S_E = robot.fk(rep.q.reshape(-1, 7)).numpy().reshape(n, T, 4, 4)
    T_R_E = np.asarray(plan.T_R_S, float) @ T_S_E
    d = np.interp(rep.t, plan.t, plan.d)
    return [
        {
            "t": t - t[0],
            "state": _state(rep.t, T_R_E[i, :, :3, 3], T_R_E[i, :, :3, :3], d, t),
            "wrench": _on_clock(rep.t, rep.wrench[i], t),
            "valid": np.ones(len(t), bool),
            "task": REPLAY_TASK,
            "source": f"replay trial {i}",
            "success": bool(rep.success[i]),
        }
        for i in range(n)
    ]


def _stats(x: np.ndarray) -> dict[str, list]:
    return {
        "min": x.min(0).tolist(),
        "max": x.max(0).tolist(),
        "mean": x.mean(0).tolist(),
        "std": x.std(0).tolist(),
        "count": [int(len(x))],
    }


def _pandas_index_metadata(index: str, column: str) -> bytes:
    """The schema metadata pandas writes for a frame indexed by ``index`` (so pd.read_parquet restores it)."""
    cols = [
        {"name": column, "field_name": column, "pandas_type": "int64", "numpy_type": "int64", "metadata": None},
        {"name": index, "field_name": index, "pandas_type": "unicode", "numpy_type": "object", "metadata": None},
    ]
    return json.dumps(
        {
            "index_columns": [index],
            "column_indexes": [],
            "columns": cols,
            "creator": {"library": "pyarrow"},
            "pandas_version": "2.2.0",
        }
    ).encode()


def write_lerobot(run_dir: Path, path: Path, force: bool = False, replays: bool = False) -> Path:
    try:
        import pyarrow as pa
        import pyarrow.parquet as pq
    except ImportError:
        raise InputError("--format lerobot needs pyarrow: pip install -e '.[lerobot]'") from None
    run_dir, path = Path(run_dir), Path(path)
    if not run_dir.is_dir():
        raise InputError(f"{run_dir}: not a folder; expected a run directory (run_dir=... of an lfd run)")
    check_target(path, force)
    store = ArtefactStore(run_dir)
    episodes, fps = demo_episodes(store, None)
    if replays:
        episodes += replay_episodes(store, fps)
    tasks = sorted({e["task"] for e in episodes}, key=[DEMO_TASK, REPLAY_TASK].index)
    cols: dict[str, list] = {k: [] for k in FEATURES}
    rows, start = [], 0
    for i, e in enumerate(episodes):
        F = len(e["t"])
        action = np.concatenate([e["state"][1:], e["state"][-1:]])
        for key, v in (
            ("observation.state", e["state"]),
            ("observation.environment_state", e["wrench"]),
            ("action", action),
        ):
            cols[key].append(v.astype(np.float32))
        cols["pose_valid"].append(e["valid"][:, None])
        cols["timestamp"].append((np.arange(F) / fps).astype(np.float32))
        cols["frame_index"].append(np.arange(F))
        cols["episode_index"].append(np.full(F, i))
        cols["index"].append(start + np.arange(F))
        cols["task_index"].append(np.full(F, tasks.index(e["task"])))
        row = {
            "episode_index": i,
            "tasks": [e["task"]],
            "length": F,
            "data/chunk_index": 0,
            "data/file_index": 0,
            "dataset_from_index": start,
            "dataset_to_index": start + F,
            "meta/episodes/chunk_index": 0,
            "meta/episodes/file_index": 0,
            "lfd/source": e["source"],
            "lfd/success": e["success"],
        }
        for key in NUMERIC:
            for stat, v in _stats(cols[key][-1].astype(float)).items():
                row[f"stats/{key}/{stat}"] = v
        rows.append(row)
        start += F
    arrays = {k: np.concatenate(v) for k, v in cols.items()}
    table = {}
    for k, v in arrays.items():
        shape = FEATURES[k]["shape"]
        if v.ndim == 2 and (shape[0] > 1 or FEATURES[k]["names"]):
            table[k] = pa.FixedSizeListArray.from_arrays(pa.array(v.ravel()), shape[0])
        else:
            table[k] = pa.array(v.reshape(-1))
    stats = {k: _stats(arrays[k].astype(float)) for k in NUMERIC}
    for k in ("timestamp", "frame_index", "episode_index", "index", "task_index"):
        stats[k] = _stats(arrays[k].reshape(-1, 1).astype(float))
    info = {
        "codebase_version": CODEBASE_VERSION,
        "robot_type": "lfd_handheld_gripper",
        "total_episodes": len(episodes),
        "total_frames": int(start),
        "total_tasks": len(tasks),
        "chunks_size": 1000,
        "data_files_size_in_mb": 100,
        "video_files_size_in_mb": 200,
        "fps": int(fps),
        "splits": {"train": f"0:{len(episodes)}"},
        "data_path": DATA_PATH,
        "video_path": None,
        "features": FEATURES,
    }
    mark = {
        "format": 1,
        "run_dir": str(run_dir.resolve()),
        "stages": {
            s: store.current_hash(s) for s in ("filter", "placement", "replay") if store.manifest(s) is not None
        },
        "frames": "{G} (demonstrations) or {E} (replays) in {R}",
        "units": {
            "position": "m",
            "quaternion": "wxyz",
            "finger_distance": "m",
            "force": "N",
            "torque": "N*m",
            "timestamp": "s",
        },
    }
    tmp = Path(tempfile.mkdtemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp"))
    root = tmp / path.name
    try:
        for sub in ("meta/episodes/chunk-000", "data/chunk-000"):
            (root / sub).mkdir(parents=True)
        pq.write_table(pa.table(table), root / DATA_PATH.format(chunk_index=0, file_index=0))
        pq.write_table(pa.Table.from_pylist(rows), root / EPISODES_PATH)
        t_tab = pa.table({"task_index": pa.array(range(len(tasks)), pa.int64()), "task": pa.array(tasks)})
        pq.write_table(
            t_tab.replace_schema_metadata({b"pandas": _pandas_index_metadata("task", "task_index")}), root / TASKS_PATH
        )
        (root / "meta/info.json").write_text(json.dumps(info, indent=2))
        (root / "meta/stats.json").write_text(json.dumps(stats, indent=2))
        (root / MARK_FILE).write_text(json.dumps(mark, indent=2))
        for p in [root, *root.rglob("*")]:
            os.chmod(p, (0o777 if p.is_dir() else 0o666) & ~_umask())
        _put_in_place(root, path)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    return path
