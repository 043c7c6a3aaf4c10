"""An ablation over regressors at the smoke size, in parallel through Hydra's joblib launcher: the
command the README gives works, and every line of each job says which job it is."""

import json
import re
import subprocess

import pytest

pytestmark = pytest.mark.slow


def test_smoke_ablation_over_regressors_in_parallel(lfd_cli, tmp_path):
    sweep = tmp_path / "sweep"
    r = subprocess.run(
        [
            lfd_cli,
            "-m",
            "hydra/launcher=parallel",
            "+experiment=smoke",
            "regressor=gmr,promp",
            "stages=[demos,filter,regressor]",
            f"cache_dir={tmp_path / 'cache'}",
            f"hydra.sweep.dir={sweep}",
        ],
        cwd=tmp_path,
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert r.returncode == 0, r.stderr[-3000:]
    names = {json.loads((sweep / str(i) / "summary.json").read_text())["regressor"]["name"] for i in (0, 1)}
    assert names == {"gmr", "promp"}
    stage_lines = [ln for ln in r.stdout.splitlines() if "[lfd]" in ln]
    assert len(stage_lines) >= 12  # 3 stages x (running, done) x 2 jobs
    assert all(re.match(r"\[job [01]\] \[lfd\] ", ln) for ln in stage_lines), stage_lines
    for job in (0, 1):
        assert any(ln.startswith(f"[job {job}] run directory: {sweep / str(job)}") for ln in r.stdout.splitlines())
