"""What goes wrong around a run (Ctrl-C, a full disk, permissions, Hydra's own syntax and groups)
ends in one line, exit 130 for Ctrl-C and 2 otherwise, never a traceback; and what lfd writes gets
the user's umask."""

from __future__ import annotations

import os
import shutil
import signal
import stat
import subprocess
import sys
from pathlib import Path

import pytest

from tests.reliability.conftest import LFD, SMALL, STAGES3, lfd
from tests.reliability.test_ownership import DEMOS, _wait_for, interruptible, one_line

SLEEPY = """
import time
from lfd.registry import register
from lfd.stats.regressors import GMRParams, GMRRegressor


@register("regressor", "sleepy", GMRParams)
class Sleepy(GMRRegressor):
    def fit(self, demos, seed=0):
        time.sleep(300)  # the interrupt lands while this runs, however fast or loaded the machine
        return super().fit(demos, seed)
"""


def test_ctrl_c_says_what_finished_and_how_to_resume(finished_run, tmp_path):
    run_dir = tmp_path / "run"
    (tmp_path / "plugins").mkdir()
    (tmp_path / "plugins" / "sleepy.py").write_text(SLEEPY)
    args = [*SMALL, STAGES3, f"run_dir={run_dir}", f"cache_dir={finished_run['cache_dir']}"]
    p = subprocess.Popen(
        [LFD, *args, "regressor=sleepy"],
        cwd=tmp_path,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env={**os.environ, "PYTHONUNBUFFERED": "1"},
        preexec_fn=interruptible,
    )
    _wait_for(p, "[lfd] regressor    running")
    p.send_signal(signal.SIGINT)
    out, err = p.communicate(timeout=60)
    r = subprocess.CompletedProcess(p.args, p.returncode, out, err)
    line = one_line(r, "interrupted", "finished stages: demos, filter", "regressor", f"run_dir={run_dir}", code=130)
    assert "Traceback" not in out + err, line
    # no partial artefacts: no temporary files, the regressor has no manifest, no summary
    assert not list(run_dir.rglob("*.tmp")) and not (run_dir / "summary.json").exists()
    assert not list((run_dir / "artefacts" / "regressor").glob("*/stage.json"))
    assert not (run_dir / ".lfd-lock").exists()
    again = lfd(tmp_path, *args)  # resumed with the built-in regressor: the finished stages are kept
    assert again.returncode == 0 and "[lfd] filter       cached" in again.stdout, again.stderr[-2000:]


def test_full_disk_is_one_line_naming_the_file(finished_run, tmp_path):
    """The disk fills while the first artefact is written (os.fsync fails with ENOSPC)."""
    run_dir = tmp_path / "run"
    child = (
        "import errno, os, sys\n"
        "import lfd.safe_io as a\n"
        "def full(fd): raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))\n"
        "a.os.fsync = full\n"
        "from lfd.app import main\n"
        "sys.argv = ['lfd', *sys.argv[1:]]\n"
        "main()\n"
    )
    r = subprocess.run(
        [sys.executable, "-c", child, *DEMOS, f"run_dir={run_dir}", f"cache_dir={finished_run['cache_dir']}"],
        cwd=tmp_path,
        capture_output=True,
        text=True,
        timeout=120,
    )
    line = one_line(r, "no space left on the device", str(run_dir))
    assert not list(run_dir.rglob("*.tmp")) and not list(run_dir.rglob("stage.json")), line


def _without_root_powers(cmd: list[str], cwd: Path) -> subprocess.CompletedProcess:
    """Run ``cmd`` so that file modes apply to it (root normally writes anything: drop that power)."""
    drop = "-dac_override,-dac_read_search"
    pre = ["setpriv", f"--bounding-set={drop}", f"--inh-caps={drop}"] if os.geteuid() == 0 else []
    env = {**os.environ, "DISPLAY": "", "WAYLAND_DISPLAY": ""}
    return subprocess.run(pre + cmd, cwd=cwd, capture_output=True, text=True, timeout=180, env=env)


@pytest.fixture
def read_only_run(finished_run, tmp_path):
    """A copy of the finished run, every folder and file of it read-only."""
    if os.geteuid() == 0 and not shutil.which("setpriv"):
        pytest.skip("running as root without setpriv: every folder is writable")
    run = tmp_path / "run"
    shutil.copytree(finished_run["run_dir"], run)
    for p in [*run.rglob("*"), run]:
        os.chmod(p, 0o555 if p.is_dir() else 0o444)
    yield run
    for p in [run, *run.rglob("*")]:
        if p.is_dir():
            os.chmod(p, 0o755)


def test_read_only_run_dir_is_refused_before_any_stage(read_only_run):
    run = read_only_run
    r = _without_root_powers(
        [LFD, *SMALL, "regressor.n_components=3", STAGES3, f"run_dir={run}", f"cache_dir={run.parent / 'cache'}"],
        run.parent,
    )
    one_line(r, f"run_dir={run}", "not writable")
    assert "[lfd]" not in r.stdout


def test_lfd_view_on_a_read_only_run_is_one_line(read_only_run):
    run = read_only_run
    r = _without_root_powers([LFD + "-view", str(run), "--what", "demo", "--max-frames", "1"], run.parent)
    one_line(r, str(run / "view"), "--out")


def test_run_dir_that_is_a_file(tmp_path):
    f = tmp_path / "results.txt"
    f.write_text("mine\n")
    r = lfd(tmp_path, *DEMOS, f"run_dir={f}")
    one_line(r, f"run_dir={f}", "is a file")
    assert f.read_text() == "mine\n"


@pytest.mark.parametrize(
    "args, fragments",
    [
        (["demos=c3d", "demos.path=${oc.env:NOPE}"], ["demos.path", "NOPE"]),
        (["demos=c3d", "demos.path=captures/*.c3d["], ["demos.path=captures/*.c3d[", "quote"]),
        (["hydra/launcher=nonexistent"], ["hydra/launcher=nonexistent", "available: local"]),
        (["hydra/launcher=ray"], ["hydra/launcher=ray", "plugin", "installed"]),
    ],
    ids=["unset-env", "unparsable-glob", "unknown-launcher", "ray-not-installed"],
)
def test_hydra_and_omegaconf_mistakes_are_one_line(tmp_path, args, fragments):
    r = lfd(tmp_path, *args, "stages=[demos]", "progress=false")
    one_line(r, *fragments)
    assert not (tmp_path / "outputs").exists()  # refused before Hydra made a run folder


def test_files_get_the_users_umask(finished_run, tmp_path):
    run_dir = tmp_path / "run"
    r = subprocess.run(
        [
            LFD,
            *SMALL[1:3],
            "demos.n_trials=1",
            "demos.plot=true",
            "progress=false",
            "stages=[demos,analysis]",
            f"run_dir={run_dir}",
            f"cache_dir={tmp_path / 'cache'}",
        ],
        cwd=tmp_path,
        capture_output=True,
        text=True,
        timeout=240,
        preexec_fn=lambda: os.umask(0o027),
    )
    assert r.returncode == 0, r.stderr[-2000:]
    files = [p for p in run_dir.rglob("*") if p.is_file() and p.name != ".lfd-lock"]
    kinds = {p.suffix for p in files}
    assert {".npz", ".json", ".png", ".md"} <= kinds, kinds
    modes = {str(p.relative_to(run_dir)): oct(stat.S_IMODE(p.stat().st_mode)) for p in files}
    assert set(modes.values()) == {"0o640"}, modes
