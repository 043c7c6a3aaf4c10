"""The whole pipeline through the real ``lfd`` command, in miniature (``+experiment=smoke``)."""

import csv
import json
import re
import subprocess

import pytest
from PIL import Image

from tests.conftest import ROOT
from tests.foundation.browser import images_in_browser, keep, screenshot

pytestmark = pytest.mark.slow


def _lfd(lfd_cli, *args, cwd=ROOT, timeout=600):
    r = subprocess.run([lfd_cli, *args], cwd=cwd, capture_output=True, text=True, timeout=timeout)
    assert r.returncode == 0, r.stderr[-3000:]
    return r


def test_one_run_writes_every_stage_the_report_and_every_figure(lfd_cli, tmp_path):
    run = tmp_path / "run"
    r = _lfd(
        lfd_cli,
        "+experiment=smoke",
        "demos.plot=true",
        "filter.figures=true",
        "regressor.figures=true",
        "base_optimiser.figures=true",
        f"cache_dir={tmp_path / 'cache'}",
        f"run_dir={run}",
        f"hydra.run.dir={tmp_path / 'hydra'}",
    )
    s = json.loads((run / "summary.json").read_text())
    assert set(s["stages"]) == {"demos", "filter", "regressor", "placement", "calibration", "replay", "analysis"}
    assert s["demos"]["all_inserted"] is True and s["replay"]["n_trials"] == 2
    assert 0.0 <= s["replay"]["success_rate"] <= 1.0 and s["placement"]["best_feasible"] is True
    a = s["analysis"]  # what decides success and the haptic signatures, from the run's own artefacts
    assert len(a["per_trial"]["success"]) == 2 == len(a["per_trial"]["landing_Fz"])
    assert set(a["outcomes"]["attribution"]["components"]) >= {"dx_mm", "dy_mm", "dyaw_deg"}
    assert {"x", "y", "yaw", "combined"} <= set(a["outcomes"]["success_vs_displacement"])
    assert a["outcomes"]["tau_z"]["twist_mean_abs_Mz"] is not None and a["outcomes"]["landing"] is not None
    assert "insert" in a["phase_aligned"]["dtw"] and a["seating_bias"]["n_demos"] == s["demos"]["n_trials"]
    figures = sorted(p.relative_to(run).as_posix() for p in (run / "figures").glob("*.png"))
    assert len(figures) >= 8
    md, html = (run / "report.md").read_text(), (run / "report.html").read_text()
    assert "## What decides success" in md and "## Haptic signatures" in md and "What decides success" in html
    for f in figures:
        assert f"]({f})" in md and f'data-file="{f}"' in html, f"{f} is not in the report"
        assert (run / f).with_suffix(".pdf").is_file(), f"{f} has no PDF twin"
        assert min(Image.open(run / f).info["dpi"]) >= 199, f"{f} is below 200 dpi"
    assert 'src="figures' not in html and html.count('<img src="data:image/png;base64,') == len(figures)
    images = images_in_browser(run / "report.html")
    assert len(images) == len(figures) and all(ok and width > 100 and alt for ok, width, alt in images), images
    shot = screenshot(run / "report.html", tmp_path / "report_screenshot.png")
    keep(shot, "report_screenshot_smoke.png")
    assert "replay" in r.stdout and re.search(r"success \d+%", r.stdout), "the final table is printed"


def test_small_multirun_and_its_aggregated_table(lfd_cli, tmp_path):
    _lfd(
        lfd_cli,
        "-m",
        "hydra/launcher=parallel",
        "+experiment=smoke",
        "calibration=none,joint_offsets",
        f"cache_dir={tmp_path / 'cache'}",
        f"hydra.sweep.dir={tmp_path / 'sweep'}",
    )
    agg = subprocess.run([lfd_cli + "-aggregate", str(tmp_path / "sweep")], capture_output=True, text=True)
    assert agg.returncode == 0, agg.stderr
    header, *rows = [line.split(",") for line in (tmp_path / "sweep/aggregate.csv").read_text().splitlines()]
    assert "calibration" in header and "replay.success_rate" in header
    cal, rate = header.index("calibration"), header.index("replay.success_rate")
    assert sorted(r[cal] for r in rows) == ["joint_offsets", "none"]
    assert all(0.0 <= float(r[rate]) <= 1.0 for r in rows)
    assert (tmp_path / "sweep/aggregate.png").stat().st_size > 1000 and (tmp_path / "sweep/aggregate.pdf").is_file()
    with open(tmp_path / "sweep/aggregate_pooled.csv") as fh:
        pooled = {(p["calibration"], p["metric"]): p for p in csv.DictReader(fh)}
    for cal in ("none", "joint_offsets"):  # one job each: the rate's n is that job's 2 replay trials
        p = pooled[(cal, "replay.success_rate")]
        assert p["n"] == "2" and p["jobs"] == "1" and p["failed"] == "0" and p["label"] == "success rate"
        assert float(p["ci_lo"]) <= float(p["mean"]) <= float(p["ci_hi"])
