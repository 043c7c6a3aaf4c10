"""examples/notebook_api.py runs as a user would run it, and its run folder reads back typed."""

import re
import subprocess
import sys

import pytest

import lfd
from lfd.types import PoseTrajectory, Reference
from tests.conftest import ROOT

pytestmark = pytest.mark.slow


def test_the_notebook_example_runs(tmp_path):
    run = tmp_path / "run"
    r = subprocess.run(
        [sys.executable, str(ROOT / "examples" / "notebook_api.py"), str(run)],
        cwd=tmp_path,
        capture_output=True,
        text=True,
        timeout=900,
    )
    assert r.returncode == 0, r.stderr[-3000:]
    out = r.stdout
    assert "stages: ['demos', 'filter', 'regressor']" in out
    rms = float(re.search(r"RMS vs the demonstrations \[mm\]: ([\d.]+)", out).group(1))
    assert 0 < rms < 30
    assert float(re.search(r"PMP max tracking error \[mm\]: ([\d.]+)", out).group(1)) < 1.0
    assert re.search(r"placement scores: \[[\d.]+, [\d.]+, None\] reasons: \['ok', 'ok', 'keep_out'\]", out), out
    assert re.search(r"replay trial: success True \| steps logged \d+", out), out
    assert "moving_average" in out and "built: MovingAverageFilter window 9" in out
    back = lfd.load_run(run)
    assert isinstance(back.artefacts["regressor"]["reference"], Reference)
    assert all(isinstance(t, PoseTrajectory) for t in back.artefacts["filter"]["trajectories"])
    assert back.summary["regressor"]["name"] == "gmr" and back.configs["regressor"]["regressor"]["name"] == "gmr"
