"""Occlusions do not silently change the reference: through the real ``lfd`` command, on the
session's synthetic C3D files with the gripper's markers blanked for seconds in one trial. The
summary and report say how many trials observed the gripper; too few at the end is excluded,
at the start refused in one line; rmse-vs-demos counts only observed times."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np
import pytest

from tests.reliability.conftest import SMALL, lfd


def _occlude(src: Path, dst: Path, t0: float, t1: float) -> Path:
    import ezc3d

    c = ezc3d.c3d(str(src))
    labels = c["parameters"]["POINT"]["LABELS"]["value"]
    rate = float(np.ravel(c["parameters"]["POINT"]["RATE"]["value"])[0])
    p = np.array(c["data"]["points"])
    frames = np.arange(p.shape[2]) / rate
    cols = [i for i, lab in enumerate(labels) if lab.startswith("G")]  # the gripper body's markers
    assert len(cols) >= 3
    sel = (frames >= t0) & (frames <= t1)
    for i in cols:
        p[:3, i, sel] = np.nan
    c["data"]["points"] = p
    c["data"]["meta_points"]["residuals"] = np.where(np.isnan(p[:1]), -1.0, 0.0)
    c.write(str(dst))
    return dst


def _folder(finished_run, tmp_path, t0, t1) -> Path:
    d = tmp_path / "demos"
    d.mkdir()
    a, b = finished_run["c3d"]
    _occlude(a, d / a.name, t0, t1)
    shutil.copy(b, d / b.name)
    return d


def _run(finished_run, tmp_path, folder, *extra):
    run_dir = tmp_path / "run"
    r = lfd(
        tmp_path,
        "demos=c3d",
        f"demos.path={folder}/*.c3d",
        *SMALL[4:],
        "stages=[demos,filter,regressor,analysis]",
        f"run_dir={run_dir}",
        f"cache_dir={finished_run['cache_dir']}",
        *extra,
    )
    return r, run_dir


def test_unseen_at_the_end_is_excluded_and_stated(finished_run, tmp_path):
    folder = _folder(finished_run, tmp_path, 7.0, 100.0)
    r, run_dir = _run(finished_run, tmp_path, folder)
    assert r.returncode == 0, r.stderr[-3000:]
    s = json.loads((run_dir / "summary.json").read_text())["regressor"]
    cov = s["coverage"]
    assert cov["min_trials_observed"] == 2 and cov["n_trials"] == 2 and cov["min_count"] == 2
    assert 2.9 < cov["excluded_s"] < 3.1, cov
    assert cov["below"] and cov["below"][0][0] == pytest.approx(7.0, abs=0.05)
    report = (run_dir / "report.md").read_text()
    assert "last 2.9" in report or "last 3.0" in report, report[:2000]
    assert "lfd: warning: regressor: the last" in r.stderr


def test_unseen_at_the_end_with_one_trial_allowed_keeps_the_full_reference(finished_run, tmp_path):
    folder = _folder(finished_run, tmp_path, 7.0, 100.0)
    r, run_dir = _run(finished_run, tmp_path, folder, "regressor.min_trials_observed=1")
    assert r.returncode == 0, r.stderr[-3000:]
    s = json.loads((run_dir / "summary.json").read_text())["regressor"]
    base = finished_run["summary"]["regressor"]
    assert s["n_query"] == base["n_query"]  # no longer cut short by the occlusion
    cov = s["coverage"]
    assert cov["min_count"] == 1 and cov["excluded_s"] == 0 and cov["below"] == []
    assert cov["spans_not_all_observed"][0][0] == pytest.approx(7.0, abs=0.05)
    assert 0.8 < cov["observed_fraction"] < 0.9


def test_unseen_at_the_start_is_refused_in_one_line(finished_run, tmp_path):
    folder = _folder(finished_run, tmp_path, 0.0, 3.0)
    r, run_dir = _run(finished_run, tmp_path, folder)
    lines = [x for x in r.stderr.strip().splitlines() if x.strip()]
    assert r.returncode == 1 and len(lines) == 1 and "Traceback" not in r.stderr, r.stderr[-3000:]
    assert "from 0.00 s to 3.0" in lines[0] and "only 1 of 2 trials observe the gripper" in lines[0], lines[0]
    assert "regressor.min_trials_observed=2" in lines[0]


def test_mostly_unseen_trial_shows_in_the_summary(finished_run, tmp_path):
    # 6 s of 10 unseen (8 s leave the filter no valid pose at all, refused there): allowed with
    # one trial, but the summary no longer hides it
    folder = _folder(finished_run, tmp_path, 1.0, 7.0)
    r, run_dir = _run(finished_run, tmp_path, folder, "regressor.min_trials_observed=1")
    assert r.returncode == 0, r.stderr[-3000:]
    cov = json.loads((run_dir / "summary.json").read_text())["regressor"]["coverage"]
    assert cov["min_count"] == 1 and 0.65 < cov["observed_fraction"] < 0.75, cov
    assert cov["spans_not_all_observed"][0] == pytest.approx([1.0, 7.0], abs=0.05)
    report = (run_dir / "report.md").read_text()
    assert "## Coverage" in report and "not all trials observe: 1.0" in report
