"""Determinism and crash recovery of the real ``lfd`` command.

* The same config and seed, run again into another run directory with a fresh demo cache, give the
  same summary.json (timings and run-specific paths aside) and bit-identical artefact arrays.
* A run killed with SIGKILL in the middle of a stage resumes with ``run_dir=<same>``: the stages
  that had finished are reported cached and the result equals the uninterrupted run's.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import time
from pathlib import Path

import numpy as np
import pytest

from tests.reliability.conftest import (
    LFD,
    SMALL,
    STAGES3,
    artefact,
    assert_arrays_identical,
    lfd,
    load_arrays,
    normalise,
)


def _summary(run_dir: Path, cache_dir: Path) -> dict:
    s = json.loads((run_dir / "summary.json").read_text())
    s.pop("config_hash")  # the whole config's hash: it includes run_dir and cache_dir
    return normalise(s, {str(run_dir): "<run>", str(cache_dir): "<cache>"})


def _artefact_meta(run_dir: Path, cache_dir: Path) -> dict:
    """Every artefact JSON and stage manifest, paths normalised, timings dropped."""
    out = {}
    for f in sorted((run_dir / "artefacts").rglob("*.json")):
        meta = json.loads(f.read_text())
        if f.name == "stage.json":  # the JSON files' digests change with the paths inside them; the npz ones must not
            meta["files"] = {k: v for k, v in meta["files"].items() if k.endswith(".npz")}
        out[str(f.relative_to(run_dir))] = normalise(meta, {str(run_dir): "<run>", str(cache_dir): "<cache>"})
    assert out
    return out


def _without_stage_flags(s: dict) -> dict:
    return {k: v for k, v in s.items() if k != "stages"}


def test_same_config_and_seed_give_identical_summary_and_artefacts(finished_run, tmp_path):
    run_b, cache_b = tmp_path / "run_b", tmp_path / "cache_b"
    r = lfd(tmp_path, *SMALL, STAGES3, f"run_dir={run_b}", f"cache_dir={cache_b}")
    assert r.returncode == 0, r.stderr[-2000:]
    assert "cached" not in r.stdout  # everything recomputed, demos regenerated into the new cache
    a = _summary(finished_run["run_dir"], finished_run["cache_dir"])
    b = _summary(run_b, cache_b)
    assert a == b
    assert [a["stages"][s]["config_hash"] for s in a["stages"]] == [b["stages"][s]["config_hash"] for s in b["stages"]]
    assert_arrays_identical(load_arrays(finished_run["run_dir"]), load_arrays(run_b))
    assert _artefact_meta(finished_run["run_dir"], finished_run["cache_dir"]) == _artefact_meta(run_b, cache_b)
    # ...and the comparison can tell runs apart: another seed gives other demonstrations
    run_c = tmp_path / "run_c"
    r = lfd(tmp_path, *SMALL, "seed=1", "stages=[demos]", f"run_dir={run_c}", f"cache_dir={tmp_path / 'cache_c'}")
    assert r.returncode == 0, r.stderr[-2000:]
    with (
        np.load(artefact(run_c, "demos", "recordings.000.npz")) as c,
        np.load(artefact(finished_run["run_dir"], "demos", "recordings.000.npz")) as ref,
    ):
        assert c["markers"].shape == ref["markers"].shape
        assert not np.array_equal(c["markers"], ref["markers"], equal_nan=True)


def _run_and_kill(cwd: Path, args: list[str], when: str, delay: float) -> tuple[str, int]:
    """Start ``lfd``; SIGKILL it ``delay`` s after the line ``[lfd] <when> running`` appears."""
    env = {**os.environ, "PYTHONUNBUFFERED": "1"}
    p = subprocess.Popen([LFD, *args], cwd=cwd, stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True, env=env)
    seen = []
    try:
        for line in p.stdout:
            seen.append(line)
            if line.startswith(f"[lfd] {when:<12} running"):
                time.sleep(delay)
                p.send_signal(signal.SIGKILL)
                break
        p.wait(timeout=120)
    finally:
        if p.poll() is None:
            p.kill()
            p.wait()
    return "".join(seen), p.returncode


@pytest.mark.parametrize(
    "when, delay, finished",
    [
        ("regressor", 0.05, ["demos", "filter"]),  # killed inside the regressor stage (~0.2 s with the NumPy EM)
        ("demos", 0.5, []),  # killed while the synthetic world generates (and caches) the trials
    ],
)
def test_killed_run_resumes_to_the_same_result(finished_run, tmp_path, when, delay, finished):
    run_k, cache_k = tmp_path / "run_k", tmp_path / "cache_k"
    args = [*SMALL, STAGES3, f"run_dir={run_k}", f"cache_dir={cache_k}"]
    out, rc = _run_and_kill(tmp_path, args, when, delay)
    assert rc == -signal.SIGKILL, (rc, out)
    assert f"[lfd] {when:<12} done" not in out, "the stage finished before the kill: nothing tested"
    assert not (run_k / "summary.json").exists()
    # resume into the same run directory
    r = lfd(tmp_path, *args)
    assert r.returncode == 0, r.stderr[-2000:]
    for s in ("demos", "filter", "regressor"):
        expect = "cached" if s in finished else "done in"
        assert f"[lfd] {s:<12} {expect}" in r.stdout, (s, r.stdout)
    res = _summary(run_k, cache_k)
    assert [s for s, v in res["stages"].items() if v["cached"]] == finished
    base = _summary(finished_run["run_dir"], finished_run["cache_dir"])
    assert _without_stage_flags(res) == _without_stage_flags(base)
    assert {s: v["config_hash"] for s, v in res["stages"].items()} == {
        s: v["config_hash"] for s, v in base["stages"].items()
    }
    assert_arrays_identical(load_arrays(finished_run["run_dir"]), load_arrays(run_k))
    assert _artefact_meta(finished_run["run_dir"], finished_run["cache_dir"]) == _artefact_meta(run_k, cache_k)
    # no half-written file under a real name was left: every artefact file is listed in a manifest
    manifests = sorted((run_k / "artefacts").rglob("stage.json"))
    assert len(manifests) == 3
    for m in manifests:
        listed = set(json.loads(m.read_text())["files"]) | {"stage.json"}
        assert {str(f.relative_to(m.parent)) for f in m.parent.rglob("*") if f.is_file()} <= listed, m.parent
