"""A plugin calling ``os._exit`` ends its stage (or its import) in one line and a nonzero exit code, never the
``lfd`` process silently with exit code 0 (``lfd.exit_guard``). The call inside a stage is a case of the
adversarial catalogue (``adversarial_bounds.plugin_calls_os_exit_0_in_its_stage``)."""

from __future__ import annotations

from tests.reliability.conftest import SMALL, STAGES3, lfd

QUITTER = """
import os, threading, time
from lfd.registry import register
from lfd.stats.regressors import GMRParams, GMRRegressor


@register("regressor", "quitter", GMRParams)
class Quitter(GMRRegressor):
    def fit(self, demos, seed=0):
        if os.environ.get("QUIT_FROM") == "thread":
            threading.Thread(target=lambda: os._exit(0), name="quitting").start()
            time.sleep(60)  # the thread ends the process long before
        os._exit(0)
"""


def _one_line(r) -> str:
    lines = [ln for ln in r.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1 and "Traceback" not in r.stderr, r.stderr[-2000:]
    return lines[0]


def _run(finished_run, tmp_path, quit_from: str):
    (tmp_path / "plugins").mkdir()
    (tmp_path / "plugins" / "quitter.py").write_text(QUITTER)
    run_dir = tmp_path / "run"
    args = [*SMALL, STAGES3, f"run_dir={run_dir}", f"cache_dir={finished_run['cache_dir']}", "regressor=quitter"]
    return run_dir, lfd(tmp_path, *args, env={"QUIT_FROM": quit_from})


def test_os_exit_0_from_a_plugins_thread_ends_the_run_nonzero_and_says_so(finished_run, tmp_path):
    run_dir, r = _run(finished_run, tmp_path, "thread")
    assert r.returncode == 1
    line = _one_line(r)
    assert "a plugin's thread (quitting" in line and "os._exit(0)" in line and "did not finish" in line
    assert not list((run_dir / "artefacts" / "regressor").glob("*/stage.json"))


def test_os_exit_at_plugin_import_is_an_error_naming_the_file(tmp_path):
    plugin = tmp_path / "plugs" / "quits.py"
    plugin.parent.mkdir()
    plugin.write_text("import os\nos._exit(0)\n")
    r = lfd(tmp_path, f"plugin_dirs=[{plugin.parent}]", "stages=[demos]")
    assert r.returncode == 2
    line = _one_line(r)
    assert str(plugin) in line and "called os._exit(0) while being imported" in line
