"""Plugins that cannot work fail before anything runs: one line naming the file, exit 2."""

import subprocess
from pathlib import Path

import pytest

from lfd import registry
from lfd.errors import ConfigError

ROOT = Path(__file__).resolve().parents[2]

NO_PROCESS = '''
from lfd.registry import Params, register


class HalfParams(Params):
    window: int = 3


@register("filter", "half", HalfParams)
class HalfFilter:
    """Has a fit but not the process(rec, markers) the filter stage calls."""

    def __init__(self, params):
        self.params = params

    def fit(self, t, X, Y, w, closed=None):
        return None
'''


def _lfd(lfd_cli, cwd, *args):
    return subprocess.run([lfd_cli, *args], cwd=cwd, capture_output=True, text=True, timeout=300)


def _one_line(stderr: str) -> str:
    lines = [l for l in stderr.splitlines() if l.strip()]
    assert len(lines) == 1, stderr
    assert "Traceback" not in stderr
    return lines[0]


def test_plugin_missing_an_interface_method_fails_at_registration(lfd_cli, tmp_path):
    plugin = tmp_path / "plugs" / "half_filter.py"
    plugin.parent.mkdir()
    plugin.write_text(NO_PROCESS)
    r = _lfd(lfd_cli, tmp_path, f"plugin_dirs=[{plugin.parent}]", "filter=half", "stages=[demos]")
    assert r.returncode == 2, r.stderr
    line = _one_line(r.stderr)
    assert str(plugin) in line and "filter 'half'" in line and "HalfFilter" in line
    assert "lacks process" in line
    assert not (tmp_path / "outputs").exists()  # nothing ran


def test_plugin_calling_sys_exit_at_import_is_an_error_not_a_silent_success(lfd_cli, tmp_path):
    plugin = tmp_path / "plugs" / "quits.py"
    plugin.parent.mkdir()
    plugin.write_text("import sys\nsys.exit()\n")
    r = _lfd(lfd_cli, tmp_path, f"plugin_dirs=[{plugin.parent}]", "stages=[demos]")
    assert r.returncode == 2, (r.returncode, r.stdout, r.stderr)
    line = _one_line(r.stderr)
    assert str(plugin) in line and "sys.exit(None)" in line
    assert not (tmp_path / "outputs").exists()


def test_plugin_dirs_naming_a_file_says_it_is_not_a_folder(lfd_cli, tmp_path):
    f = tmp_path / "my_plugin.py"
    f.write_text("")
    r = _lfd(lfd_cli, tmp_path, f"plugin_dirs=[{f}]", "stages=[demos]")
    assert r.returncode == 2, r.stderr
    line = _one_line(r.stderr)
    assert str(f) in line and "is not a folder" in line


def test_builtins_and_the_example_plugin_satisfy_their_interfaces():
    registry.discover([ROOT / "plugins"])
    for kind in registry.KINDS:
        assert registry.entries(kind), kind
        for name, e in registry.entries(kind).items():
            assert registry._missing(kind, e.impl) == [], (kind, name)
    assert registry.get("filter", "moving_average").origin.endswith("moving_average_filter.py")


def test_a_factory_is_checked_when_built(tmp_path):
    (tmp_path / "factory.py").write_text(
        "from lfd.control.controllers import ControllerParams\nfrom lfd.registry import register\n\n"
        "@register('controller', 'lazy', ControllerParams)\ndef make(params):\n    return object()\n"
    )
    registry.discover([tmp_path])
    with pytest.raises(ConfigError, match=r"factory\.py: controller 'lazy' \(make\) lacks reset, __call__"):
        registry.build("controller", {"name": "lazy"})
