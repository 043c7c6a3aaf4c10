"""``python -m lfd.studies.haptic_floor`` on a real run, and its one-line refusals."""

import re
import subprocess
import sys

import numpy as np

from lfd.studies.haptic_floor import run_floor


def _cli(*args):
    return subprocess.run(
        [sys.executable, "-m", "lfd.studies.haptic_floor", *map(str, args)], capture_output=True, text=True, timeout=120
    )


def test_the_floor_of_a_real_run_is_printed_per_demonstration(finished_run):
    r = _cli(finished_run["run_dir"])
    assert r.returncode == 0, r.stderr
    rows, trials = run_floor(finished_run["run_dir"])
    lines = [ln for ln in r.stdout.splitlines() if ln.startswith("demonstration ")]
    assert len(lines) == len(trials) == len(rows) >= 2
    torque = [float(x) for x in re.findall(r"N\*m \(norm ([0-9.]+)\)", r.stdout)]
    np.testing.assert_allclose(torque, np.linalg.norm(rows[:, 3:], axis=1), atol=1e-4)
    assert np.all(np.isfinite(rows)) and np.all(rows >= 0)


def test_a_folder_that_is_no_run_is_refused_in_one_line(tmp_path):
    r = _cli(tmp_path)
    assert r.returncode == 2 and len(r.stderr.strip().splitlines()) == 1 and "not an lfd run directory" in r.stderr
