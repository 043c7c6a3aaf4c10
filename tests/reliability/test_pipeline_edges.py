"""Edge cases of the later stages through the real ``lfd`` command: what the user sees when the
data lead nowhere (no feasible robot base)."""

from __future__ import annotations

import shutil

from tests.reliability.conftest import SMALL, lfd

# a 1-candidate grid right on the receptacle (inside the keep-out radius), a 10 Hz reference and
# the largest solver step so the one candidate costs little
NO_FEASIBLE_BASE = [
    "base_optimiser.nx=1",
    "base_optimiser.ny=1",
    "base_optimiser.x_range=[-0.01,0.01]",
    "base_optimiser.y_range=[-0.01,0.01]",
    "base_optimiser.refine=none",
    "solver.compile=false",
    "solver.max_dt=0.05",
    "solver.converge_s=0.1",
    "regressor.rate_hz=10",
]


def test_no_feasible_base_is_one_clear_line(finished_run, tmp_path):
    run_dir = tmp_path / "run"
    shutil.copytree(finished_run["run_dir"], run_dir)
    r = lfd(
        tmp_path,
        *SMALL,
        *NO_FEASIBLE_BASE,
        "stages=[demos,filter,regressor,placement,calibration]",
        f"run_dir={run_dir}",
        f"cache_dir={finished_run['cache_dir']}",
    )
    assert "Traceback" not in r.stderr and "Error executing job" not in r.stderr, r.stderr[-1500:]
    if r.returncode:
        lines = [ln for ln in r.stderr.splitlines() if ln.startswith("lfd: ")]
        assert len(lines) == 1 and ("feasible" in lines[0] or "placement" in lines[0]), r.stderr[-1500:]
