"""Plugins fail early and clearly: the README's snippet runs as written, an exception inside plugin
code names the plugin, its file and line and the stage, wrong output shapes are caught where the
stage receives them, import errors keep their line."""

import json
import re
import textwrap

import numpy as np
import pytest

from lfd import registry
from lfd.kinematics.costs import make_cost
from lfd.kinematics.robot import load_robot, robot_config
from lfd.plugin_checks import PluginOutputError
from lfd.registry import PluginError
from tests.conftest import ROOT
from tests.reliability.conftest import lfd

SMOKE = ["+experiment=smoke", "progress=false"]


def _readme_plugin():
    """The python block and the command of the README's 'Adding a plugin' section, as written."""
    text = (ROOT / "README.md").read_text()
    section = text[text.index("## Adding a plugin") :]
    section = section[: section.index("\n## ", 3)]
    code = re.search(r"```python\n(.*?)```", section, re.S).group(1)
    command = re.search(r"```bash\n(.*?)```", section, re.S).group(1).strip()
    return code, command


def test_the_readmes_plugin_snippet_runs_as_written(tmp_path):
    code, command = _readme_plugin()
    name = re.match(r"# (plugins/\w+\.py)", code).group(1)
    (tmp_path / name).parent.mkdir()
    (tmp_path / name).write_text(code)
    assert command.startswith(".venv/bin/lfd ")
    args = command.split()[1:]
    r = lfd(
        tmp_path,
        *args,
        *SMOKE,
        "stages=[demos,filter]",
        f"cache_dir={tmp_path / 'cache'}",
        f"run_dir={tmp_path / 'run'}",
    )
    assert r.returncode == 0, r.stderr[-2000:]
    s = json.loads((tmp_path / "run" / "summary.json").read_text())
    assert s["filter"]["name"] == "my_filter" and s["filter"]["pos_err_mm_rms"] < 1.0
    stage = json.loads(next((tmp_path / "run" / "artefacts" / "filter").glob("*/stage.json")).read_text())
    assert stage["config"]["filter"]["half_window"] == 4


BAD = """\
import numpy as np
from lfd.mocap.filters import FilterParams, KabschFilter
from lfd.registry import register


@register("filter", "boom", FilterParams)
class Boom(KabschFilter):
    def smooth(self, t, T, segments):
        scale = {"a": 1.0}
        return T * scale["b"]
"""


def test_an_exception_in_plugin_code_is_one_line_naming_plugin_file_line_and_stage(tmp_path):
    (tmp_path / "plugins").mkdir()
    (tmp_path / "plugins" / "boom.py").write_text(BAD)
    common = [*SMOKE, "filter=boom", "stages=[demos,filter]", f"cache_dir={tmp_path / 'cache'}"]
    r = lfd(tmp_path, *common, f"run_dir={tmp_path / 'run'}")
    assert r.returncode == 1
    err = r.stderr.strip()
    assert "\n" not in err and "Traceback" not in err, err
    assert err.startswith("lfd: stage filter: plugin filter 'boom' raised KeyError: 'b' at ")
    assert f"{tmp_path / 'plugins' / 'boom.py'}:10 (in Boom.smooth)" in err and "LFD_DEBUG=1" in err
    r = lfd(tmp_path, *common, f"run_dir={tmp_path / 'run2'}", env={"LFD_DEBUG": "1"})
    assert r.returncode == 1 and "Traceback (most recent call last)" in r.stderr
    assert 'return T * scale["b"]' in r.stderr and r.stderr.strip().splitlines()[-1].startswith("lfd: stage filter")


def _load(tmp_path, source: str, name="p.py"):
    d = tmp_path / "plugins"
    d.mkdir(parents=True, exist_ok=True)
    (d / name).write_text(textwrap.dedent(source))
    registry.discover([d])
    return d / name


def test_import_errors_keep_the_line_number(tmp_path):
    with pytest.raises(PluginError, match=r"broken\.py:3: failed to import: ZeroDivisionError"):
        _load(tmp_path, "import numpy\n\nx = 1 / 0\n", "broken.py")
    with pytest.raises(PluginError, match=r"syntax\.py:2: failed to import: SyntaxError"):
        _load(tmp_path / "s", "x = 1\ndef f(:\n", "syntax.py")


def test_a_regressors_predict_of_the_wrong_shape_is_caught_with_both_shapes(tmp_path):
    _load(
        tmp_path,
        """
        import numpy as np
        from lfd.registry import register
        from lfd.stats.regressors import CommonParams, DemoRegressor

        @register("regressor", "flat", CommonParams)
        class Flat(DemoRegressor):
            def fit(self, demos, seed=0):
                return self
            def predict(self, t):
                return np.zeros((len(t), 3)), np.zeros((len(t), 7, 7))
        """,
    )
    reg = registry.build("regressor", {"name": "flat"})
    with pytest.raises(
        PluginOutputError, match=r"regressor 'flat': predict returned mean of shape \(5, 3\); expected \(5, 7\)"
    ):
        reg.predict(np.linspace(0, 1, 5))
    # built-ins are not wrapped
    assert "predict" not in vars(registry.build("regressor", {"name": "gmr"}))


def test_a_filters_process_of_the_wrong_shape_is_caught_at_the_stage(tmp_path):
    _load(
        tmp_path,
        """
        from lfd.mocap.filters import FilterParams, KabschFilter
        from lfd.registry import register

        @register("filter", "short", FilterParams)
        class Short(KabschFilter):
            def process(self, rec, markers):
                traj, rep = super().process(rec, markers)
                traj.d_G = traj.d_G[:-1]
                return traj, rep
        """,
    )
    r = lfd(
        tmp_path,
        *SMOKE,
        "filter=short",
        "stages=[demos,filter]",
        f"cache_dir={tmp_path / 'cache'}",
        f"run_dir={tmp_path / 'run'}",
    )
    assert r.returncode == 1 and r.stderr.strip().count("\n") == 0, r.stderr
    assert re.fullmatch(
        r"lfd: stage filter: plugin plugins/p.py: filter 'short': process returned trajectory.d_G "
        r"of shape \((\d+),\); expected \((\d+),\)",
        r.stderr.strip(),
    ), r.stderr
    n_got, n_want = map(int, re.findall(r"\((\d+),\)", r.stderr))
    assert n_got == n_want - 1


def test_a_costs_value_grad_of_the_wrong_shape_is_caught_when_bound(tmp_path):
    _load(
        tmp_path,
        """
        from lfd.kinematics.costs import Cost
        from lfd.registry import register

        @register("cost", "columns")
        class Columns(Cost):
            def value_grad(self, q, J, H, K, logdet):
                return q[:, :1], q
        """,
    )
    robot = load_robot(robot_config())
    with pytest.raises(
        PluginOutputError,
        match=r"cost 'columns': value_grad \(on a batch of B = 2\) returned h of shape \(2, 1\); expected \(2,\)",
    ):
        make_cost({"name": "columns"}, robot)
