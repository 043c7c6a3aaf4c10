"""docs/plugins.md shows a complete plugin of every kind; this runs them as the page writes them (the
blocks whose first line is ``# plugins/<file>.py``), all selected in one smoke run."""

from __future__ import annotations

import json
import re
import subprocess

import pytest

from lfd import registry
from tests.conftest import ROOT

BLOCK = re.compile(r"```python\n# plugins/(\w+\.py)\n(.*?)```", re.S)
SELECTED = {
    "filter": "median",
    "regressor": "smoothed_baseline",
    "cost": "elbow_up",
    "base_optimiser": "random",
    "calibration": "oracle",
    "controller": "pd",
    "adaptation": "slow_on_contact",
}


def _plugins(folder):
    folder.mkdir()
    blocks = BLOCK.findall((ROOT / "docs" / "plugins.md").read_text())
    for name, code in blocks:
        (folder / name).write_text(code)
    return [name for name, _ in blocks]


def test_the_pages_plugins_register_with_their_kinds_bases(tmp_path):
    files = _plugins(tmp_path / "plugins")
    assert len(files) == len(SELECTED), files
    registry.discover([tmp_path / "plugins"])
    for kind, name in SELECTED.items():
        entry = registry.get(kind, name)
        assert entry.origin.endswith(".py") and issubclass(entry.params, registry.params_base(kind))


@pytest.mark.slow  # one smoke run for the seven plugins together (the whole pipeline, 2 replay trials)
def test_the_pages_plugins_run_together_in_a_smoke_run(lfd_cli, tmp_path):
    _plugins(tmp_path / "plugins")
    run = tmp_path / "run"
    r = subprocess.run(
        [
            lfd_cli,
            "+experiment=smoke",
            f"plugin_dirs=[{tmp_path / 'plugins'}]",
            *(f"{k}={v}" for k, v in SELECTED.items()),
            f"run_dir={run}",
            f"cache_dir={tmp_path / 'cache'}",
            f"hydra.run.dir={tmp_path / 'hydra'}",
            "progress=false",
        ],
        cwd=tmp_path,
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert r.returncode == 0, r.stderr[-3000:]
    s = json.loads((run / "summary.json").read_text())
    assert s["filter"]["name"] == "median" and s["regressor"]["name"] == "smoothed_baseline"
    assert s["calibration"]["method"] == "oracle" and s["replay"]["controller"] == "pd"
