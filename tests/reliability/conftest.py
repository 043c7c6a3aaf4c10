"""Shared pieces of the reliability suite: a small finished run, CLI helpers, file snapshots.

A session fixture runs a short pipeline (demos, filter, regressor on 2 synthetic trials of 10 s,
figures off, K = 4) once through the real ``lfd`` console script; tests copy its run directory and
reuse its synthetic C3D files as the raw material they corrupt.
"""

from __future__ import annotations

import hashlib
import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

LFD = str(Path(sys.executable).with_name("lfd"))

# cheap, figure-free options of the first three stages; 2 trials x 10 s
SMALL = [
    "demos.n_trials=2",
    "demos.duration=10",
    "demos.render=false",
    "demos.plot=false",
    "filter.figures=false",
    "regressor.figures=false",
    "regressor.n_components=4",
    "progress=false",
]
STAGES3 = "stages=[demos,filter,regressor]"

# summary keys that are wall-clock timings (everything else must be reproducible)
TIMING_KEYS = {
    "seconds",
    "generation_s",
    "fit_s",
    "predict_s",
    "solve_s",
    "compile_s",
    "wall_s",
    "elapsed_s",
    "sweep_s",
    "refine_s",
    "robot_steps_per_s",
    "steps_per_s",
    "realtime_factor",
}


def is_timing(key: str) -> bool:
    return key in TIMING_KEYS or key.startswith("realtime_factor") or key.endswith("_per_s")


def lfd(cwd, *args, timeout=240, env=None) -> subprocess.CompletedProcess:
    e = {**os.environ, "PYTHONUNBUFFERED": "1", **(env or {})}
    return subprocess.run([LFD, *args], cwd=cwd, capture_output=True, text=True, timeout=timeout, env=e)


def snapshot(folder: Path) -> dict[str, str]:
    """sha256 of every file under ``folder`` (relative path -> digest)."""
    folder = Path(folder)
    return {
        str(p.relative_to(folder)): hashlib.sha256(p.read_bytes()).hexdigest()
        for p in sorted(folder.rglob("*"))
        if p.is_file()
    }


def run_results(run_dir: Path) -> dict[str, str]:
    """``snapshot`` of a run folder without what records each command that ran there (Hydra's
    ``.hydra/<stamp>/`` and the log the command appends to): what a failed command must leave as it was."""
    return {k: v for k, v in snapshot(run_dir).items() if not k.startswith(".hydra/") and k != "app.log"}


def normalise(obj, paths: dict[str, str]):
    """Drop timing keys, replace run-specific path prefixes by placeholders (recursively)."""
    if isinstance(obj, dict):
        return {k: normalise(v, paths) for k, v in obj.items() if not is_timing(k)}
    if isinstance(obj, list):
        return [normalise(v, paths) for v in obj]
    if isinstance(obj, str):
        for real, tag in sorted(paths.items(), key=lambda kv: -len(kv[0])):
            obj = obj.replace(real, tag)
        return obj
    return obj


def load_arrays(run_dir: Path) -> dict[str, np.ndarray]:
    """Every array of every artefact under ``run_dir/artefacts`` ("stage/hash/file:key" -> array)."""
    out = {}
    root = Path(run_dir) / "artefacts"
    for f in sorted(root.rglob("*.npz")):
        with np.load(f, allow_pickle=False) as z:
            for k in z.files:
                out[f"{f.relative_to(root)}:{k}"] = z[k]
    assert out, f"no artefacts under {root}"
    return out


def artefact(run_dir: Path, stage: str, name: str) -> Path:
    """The one ``<name>`` file of ``stage`` under run_dir/artefacts (whatever the store's layout)."""
    found = sorted((Path(run_dir) / "artefacts" / stage).rglob(name))
    assert len(found) == 1, found
    return found[0]


def assert_arrays_identical(a: dict, b: dict) -> None:
    assert sorted(a) == sorted(b)
    for k in a:
        assert a[k].dtype == b[k].dtype and a[k].shape == b[k].shape, k
        np.testing.assert_array_equal(a[k], b[k], err_msg=k)


@pytest.fixture(scope="session")
def finished_run(tmp_path_factory):
    """A finished 3-stage run: {"cwd", "run_dir", "cache_dir", "c3d": [files], "summary": dict}."""
    root = tmp_path_factory.mktemp("baseline")
    run_dir, cache = root / "run", root / "cache"
    r = lfd(root, *SMALL, STAGES3, f"run_dir={run_dir}", f"cache_dir={cache}")
    assert r.returncode == 0, r.stderr[-3000:]
    summary = json.loads((run_dir / "summary.json").read_text())
    c3d = sorted(Path(summary["demos"]["folder"]).glob("*.c3d"))
    assert len(c3d) == 2
    return {"cwd": root, "run_dir": run_dir, "cache_dir": cache, "c3d": c3d, "summary": summary, "stdout": r.stdout}


@pytest.fixture
def earlier_run(finished_run, tmp_path):
    """A private copy of the finished run (a run_dir that already holds results) + its snapshot."""
    dst = tmp_path / "earlier"
    shutil.copytree(finished_run["run_dir"], dst)
    return dst, run_results(dst)
