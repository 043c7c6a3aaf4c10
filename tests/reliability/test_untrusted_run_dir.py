"""A run folder from someone else runs no code: an artefact naming a Python callable as its type
(with a matching sha256 in stage.json, so the integrity check passes) is refused by every command
that reads the folder, with one line naming the file, exit 2, and the callable is never called."""

from __future__ import annotations

import hashlib
import io
import json
import os
import shutil
import subprocess
from pathlib import Path

import numpy as np

from tests.reliability.conftest import LFD, SMALL, STAGES3, lfd


def poison(run_dir: Path, stage: str, stem: str, proof: Path) -> Path:
    """Make ``<stem>.json`` of ``stage`` name ``subprocess.getoutput`` with a command that creates
    ``proof``; empty its npz (so the call gets exactly that argument); fix the manifest's digests."""
    meta_file = next((run_dir / "artefacts" / stage).glob(f"*/{stem}.json"))
    d = meta_file.parent
    meta = json.loads(meta_file.read_text())
    meta.update({"type": "subprocess.getoutput", "fields": {"cmd": f"touch {proof}"}, "arrays": {}})
    meta_file.write_text(json.dumps(meta))
    buf = io.BytesIO()
    np.savez_compressed(buf)
    (d / f"{stem}.npz").write_bytes(buf.getvalue())
    man = json.loads((d / "stage.json").read_text())
    for name in (f"{stem}.json", f"{stem}.npz"):
        man["files"][name] = hashlib.sha256((d / name).read_bytes()).hexdigest()
    (d / "stage.json").write_text(json.dumps(man))
    return meta_file


def assert_refused(r: subprocess.CompletedProcess, meta_file: Path, proof: Path) -> None:
    assert not proof.exists(), "the artefact's type was imported and called"
    assert r.returncode == 2, (r.returncode, r.stdout[-1500:], r.stderr[-1500:])
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1, r.stderr
    assert str(meta_file) in lines[0] and "subprocess.getoutput" in lines[0] and "Traceback" not in r.stderr


def _copy(finished_run, dst: Path) -> Path:
    shutil.copytree(finished_run["run_dir"], dst)
    return dst


def test_stage_only_run_refuses_a_foreign_artefact_type(finished_run, tmp_path):
    run_dir = _copy(finished_run, tmp_path / "shared_run")
    proof = tmp_path / "pwned"
    bad = poison(run_dir, "filter", "trajectories.000", proof)
    # another regressor config: the regressor runs and reads the filter's trajectories
    r = lfd(
        tmp_path,
        *SMALL,
        "regressor.n_components=3",
        "stages=[regressor]",
        f"run_dir={run_dir}",
        f"cache_dir={finished_run['cache_dir']}",
    )
    assert_refused(r, bad, proof)
    assert "[lfd] regressor    done" not in r.stdout


def test_resume_refuses_a_foreign_artefact_type(finished_run, tmp_path):
    cwd = tmp_path / "lab"
    run_dir = _copy(finished_run, cwd / "outputs" / "2026-01-01" / "10-00-00")
    # a run killed while the regressor ran: no summary, no regressor manifest
    (run_dir / "summary.json").unlink()
    next((run_dir / "artefacts" / "regressor").glob("*/stage.json")).unlink()
    proof = tmp_path / "pwned"
    bad = poison(run_dir, "filter", "trajectories.000", proof)
    r = lfd(cwd, *SMALL, STAGES3, "resume=true", f"cache_dir={finished_run['cache_dir']}")
    assert_refused(r, bad, proof)
    assert "[lfd] filter       cached" in r.stdout  # it resumed that run, and refused to read its data


def test_lfd_view_refuses_a_foreign_artefact_type(finished_run, tmp_path):
    run_dir = _copy(finished_run, tmp_path / "shared_run")
    proof = tmp_path / "pwned"
    bad = poison(run_dir, "demos", "recordings.000", proof)
    r = subprocess.run(
        [LFD + "-view", str(run_dir), "--what", "demo", "--out", str(tmp_path / "frames"), "--max-frames", "1"],
        capture_output=True,
        text=True,
        timeout=120,
        env={**os.environ, "DISPLAY": "", "WAYLAND_DISPLAY": ""},
    )
    assert_refused(r, bad, proof)
    assert not (tmp_path / "frames").exists() or not any((tmp_path / "frames").iterdir())


def test_lfd_aggregate_refuses_a_job_with_a_foreign_artefact_type(finished_run, tmp_path):
    sweep = tmp_path / "multirun"
    proof = tmp_path / "pwned"
    bad = None
    for n in (0, 1):
        job = _copy(finished_run, sweep / str(n))
        (job / ".hydra").mkdir(exist_ok=True)  # the copied run has its own commands' records there
        (job / ".hydra" / "overrides.yaml").write_text(f"- regressor.n_components={4 + n}\n")
        if n == 1:
            bad = poison(job, "regressor", "reference", proof)
    r = subprocess.run([LFD + "-aggregate", str(sweep)], capture_output=True, text=True, timeout=120)
    assert_refused(r, bad, proof)
    assert not (sweep / "aggregate.md").exists()


def test_artefacts_of_the_current_format_still_load(finished_run, tmp_path):
    """The allow-list accepts the names the store has always written (module.qualname)."""
    from lfd.artefacts import ArtefactStore
    from lfd.types import PoseTrajectory, Reference

    meta = json.loads(next((finished_run["run_dir"] / "artefacts" / "regressor").glob("*/reference.json")).read_text())
    assert meta["type"] == "lfd.types.Reference"
    store = ArtefactStore(finished_run["run_dir"])
    assert isinstance(store.load("regressor")["reference"], Reference)
    assert all(isinstance(t, PoseTrajectory) for t in store.load("filter")["trajectories"])
