"""lfd deletes and overwrites nothing it did not write, and one process at a time writes a run dir.

* ``demos.output_dir`` pointing at a user's capture folder is refused; a folder lfd generated into
  (it carries lfd's mark) is regenerated when the demos config changes.
* ``run_dir`` pointing at a folder of someone's files is refused unless it carries lfd's run marker.
* ``resume=true`` picks only lfd runs at <outputs>/<date>/<time>, and never rewrites the summary and
  report of a run that finished with another config.
* A second ``lfd`` into a run dir that a live ``lfd`` holds is refused naming the holder's pid; the
  lock of a killed process is taken over.
"""

from __future__ import annotations

import json
import os
import shutil
import signal
import socket
import subprocess
import time
from pathlib import Path

import pytest

from tests.reliability.conftest import LFD, SMALL, STAGES3, lfd, snapshot

DEMOS = [*SMALL[:4], "progress=false", "stages=[demos]"]


def one_line(r: subprocess.CompletedProcess, *fragments: str, code: int = 2) -> str:
    assert r.returncode == code, (r.returncode, r.stdout[-1500:], r.stderr[-1500:])
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in r.stderr, r.stderr
    for f in fragments:
        assert f in lines[0], (f, lines[0])
    return lines[0]


def _user_captures(folder: Path, finished_run) -> dict:
    folder.mkdir(parents=True)
    for i, src in enumerate(finished_run["c3d"]):
        (folder / f"trial_{i:02d}.c3d").write_bytes(src.read_bytes()[::-1])  # a user's own files
    (folder / "notes.txt").write_text("session 3, subject B\n")
    return snapshot(folder)


def test_demos_output_dir_with_a_users_captures_is_refused(finished_run, tmp_path):
    captures = tmp_path / "my_captures"
    before = _user_captures(captures, finished_run)
    r = lfd(tmp_path, *DEMOS, f"demos.output_dir={captures}", f"run_dir={tmp_path / 'run'}")
    one_line(r, f"demos.output_dir={captures}", "trial_00.c3d")
    assert snapshot(captures) == before
    assert not any(p.name.startswith(".my_captures.tmp") for p in tmp_path.iterdir())


def test_demos_output_dir_that_lfd_generated_is_regenerated_for_a_new_config(tmp_path):
    out = tmp_path / "generated"
    r = lfd(tmp_path, *DEMOS, f"demos.output_dir={out}", f"run_dir={tmp_path / 'a'}")
    assert r.returncode == 0, r.stderr[-2000:]
    assert (out / ".lfd-demos").is_file() and (out / "trial_01.c3d").is_file()
    old = (out / "trial_00.c3d").read_bytes()
    # a user file dropped in later makes the folder foreign again: refused, nothing touched
    (out / "mine.txt").write_text("keep me")
    r = lfd(tmp_path, *DEMOS, "demos.duration=8", f"demos.output_dir={out}", f"run_dir={tmp_path / 'b'}")
    one_line(r, "mine.txt")
    assert (out / "trial_00.c3d").read_bytes() == old
    (out / "mine.txt").unlink()
    r = lfd(tmp_path, *DEMOS, "demos.duration=8", f"demos.output_dir={out}", f"run_dir={tmp_path / 'b'}")
    assert r.returncode == 0, r.stderr[-2000:]
    assert (out / "trial_00.c3d").read_bytes() != old  # lfd's own files, replaced for the new config


def test_run_dir_holding_someone_elses_files_is_refused(finished_run, tmp_path):
    theirs = tmp_path / "paper_results"
    theirs.mkdir()
    (theirs / "report.md").write_text("# my hand-written report\n")
    (theirs / "summary.json").write_text('{"mine": true}\n')
    before = snapshot(theirs)
    r = lfd(tmp_path, *DEMOS, f"run_dir={theirs}", f"cache_dir={finished_run['cache_dir']}")
    one_line(r, f"run_dir={theirs}", "not an lfd run", "report.md")
    assert "[lfd] demos" not in r.stdout
    assert snapshot(theirs) == before
    # an empty folder, or one with lfd's marker, is fine
    empty = tmp_path / "empty"
    empty.mkdir()
    r = lfd(tmp_path, *DEMOS, f"run_dir={empty}", f"cache_dir={finished_run['cache_dir']}")
    assert r.returncode == 0, r.stderr[-2000:]
    assert json.loads((empty / ".lfd-run.json").read_text())["lfd"] == "run"


def test_run_dir_from_before_the_marker_counts_as_lfds(finished_run, tmp_path):
    old = tmp_path / "old_run"
    shutil.copytree(finished_run["run_dir"], old)
    (old / ".lfd-run.json").unlink()
    r = lfd(tmp_path, *SMALL, STAGES3, f"run_dir={old}", f"cache_dir={finished_run['cache_dir']}")
    assert r.returncode == 0, r.stderr[-2000:]
    assert all(f"[lfd] {s:<12} cached" in r.stdout for s in ("demos", "filter", "regressor"))
    assert (old / ".lfd-run.json").is_file()


def test_resume_ignores_folders_that_are_not_lfd_runs(finished_run, tmp_path):
    cwd = tmp_path / "lab"
    theirs = cwd / "outputs" / "2020-01-01" / "analysis"
    theirs.mkdir(parents=True)
    (theirs / "summary.json").write_text('{"mine": true}\n')
    (theirs / "report.md").write_text("# notes\n")
    before = snapshot(theirs)
    r = lfd(cwd, *DEMOS, "resume=true", f"cache_dir={finished_run['cache_dir']}")
    one_line(r, "resume=true", "no earlier lfd run")
    assert snapshot(theirs) == before


def test_resume_never_rewrites_a_finished_run_of_another_config(finished_run, tmp_path):
    cwd = tmp_path / "lab"
    earlier = cwd / "outputs" / "2026-01-01" / "10-00-00"
    shutil.copytree(finished_run["run_dir"], earlier)
    before = snapshot(earlier)
    cache = f"cache_dir={finished_run['cache_dir']}"
    r = lfd(cwd, *SMALL, "regressor.n_components=3", STAGES3, "resume=true", cache)
    one_line(r, "resume=true", str(earlier), "another config")
    assert snapshot(earlier) == before
    # the same config resumes it: every stage cached, its files stay byte-identical but the summary
    r = lfd(cwd, *SMALL, STAGES3, "resume=true", cache)
    assert r.returncode == 0, r.stderr[-2000:]
    assert all(f"[lfd] {s:<12} cached" in r.stdout for s in ("demos", "filter", "regressor"))
    assert f"run directory: {earlier}" in r.stdout
    after = snapshot(earlier)
    kept = [k for k in before if k != "summary.json"]
    assert {k: after[k] for k in kept} == {k: before[k] for k in kept}


def interruptible() -> None:
    """In the child before it starts lfd: SIGINT as a terminal's Ctrl-C finds it. An ignored SIGINT is
    inherited, and a suite started as a background job of a non-interactive shell has it ignored (POSIX):
    the interrupt then never landed and the test failed however fast the stage."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def _wait_for(proc: subprocess.Popen, text: str, timeout: float = 120) -> str:
    out = ""
    t0 = time.time()
    while text not in out:
        line = proc.stdout.readline()
        if not line:
            raise AssertionError(f"lfd ended before {text!r}: {out}")
        out += line
        assert time.time() - t0 < timeout, out
    return out


def test_second_lfd_into_a_held_run_dir_is_refused_naming_the_holder(finished_run, tmp_path):
    run_dir = tmp_path / "run"
    # the first run holds the folder through placement (seconds; the regressor stage alone is over in
    # less time than the second lfd takes to start)
    first = subprocess.Popen(
        [
            LFD,
            *SMALL,
            "stages=[demos,filter,regressor,placement]",
            f"run_dir={run_dir}",
            f"cache_dir={finished_run['cache_dir']}",
        ],
        cwd=tmp_path,
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
        env={**os.environ, "PYTHONUNBUFFERED": "1"},
        preexec_fn=interruptible,
    )
    try:
        _wait_for(first, "[lfd] placement    running")
        r = lfd(tmp_path, *SMALL, STAGES3, f"run_dir={run_dir}", f"cache_dir={finished_run['cache_dir']}")
        one_line(r, f"pid {first.pid}", str(run_dir))
        assert "[lfd]" not in r.stdout
    finally:
        first.send_signal(signal.SIGINT)
        first.wait(60)
    assert not (run_dir / ".lfd-lock").exists()  # released on the way out


def test_stale_lock_of_a_killed_process_is_taken_over(finished_run, tmp_path):
    run_dir = tmp_path / "run"
    run_dir.mkdir()
    dead = subprocess.Popen(["true"])
    dead.wait()
    (run_dir / ".lfd-lock").write_text(
        json.dumps({"pid": dead.pid, "host": socket.gethostname(), "started": "2026-01-01T00:00:00+0000"})
    )
    r = lfd(tmp_path, *DEMOS, f"run_dir={run_dir}", f"cache_dir={finished_run['cache_dir']}")
    assert r.returncode == 0, r.stderr[-2000:]
    assert (run_dir / "summary.json").is_file() and not (run_dir / ".lfd-lock").exists()


def test_hydra_job_folder_inside_run_dir_is_not_foreign(tmp_path):
    """``hydra.run.dir`` inside ``run_dir``: Hydra made that folder for this job before lfd looks; any
    other folder there is still somebody else's."""
    from lfd import rundir
    from lfd.errors import ConfigError

    run = tmp_path / "run"
    job = run / "hydra"
    (job / ".hydra").mkdir(parents=True)
    rundir.check_run_dir(run, job_dir=job)  # accepted
    with pytest.raises(ConfigError, match="not an lfd run"):
        rundir.check_run_dir(run)  # the same folder from another job's point of view
    (run / "notes").mkdir()
    with pytest.raises(ConfigError, match="holds notes"):
        rundir.check_run_dir(run, job_dir=job)
