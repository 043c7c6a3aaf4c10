"""The scaling curves run end to end at tiny sizes (`python -m benchmarks.run -k scaling --quick`):
every curve gets its table and its figure, and the real report is left alone."""

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from benchmarks import curves
from benchmarks.memory import PeakRSS

ROOT = Path(__file__).resolve().parents[2]
SLUGS = ("placement_bases", "placement_length", "replay_trials", "replay_workers", "gmr_samples", "gmr_components")


def test_peak_rss_sees_an_allocation_and_a_child():
    with PeakRSS() as m:
        a = np.ones(40 * 2**20 // 8)  # 40 MB, touched
        del a
    assert 35 < m.mb < 200
    with PeakRSS(interval=0.01) as c:
        subprocess.run([sys.executable, "-c", "import time; b = bytearray(60 * 2**20); time.sleep(0.5)"], check=True)
    assert c.mb > 50  # the child's 60 MB, sampled while it slept


@pytest.mark.slow
def test_quick_scaling_curves_write_tables_and_figures(tmp_path):
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH", "")])}
    md, out, figs = tmp_path / "B.md", tmp_path / "r.json", tmp_path / "fig"
    p = subprocess.run(
        [
            sys.executable,
            "-m",
            "benchmarks.run",
            "-k",
            "scaling",
            "--quick",
            "--out",
            str(out),
            "--markdown",
            str(md),
            "--figures",
            str(figs),
        ],
        cwd=ROOT,
        env=env,
        capture_output=True,
        text=True,
        timeout=1200,
    )
    assert p.returncode == 0, p.stdout[-3000:] + p.stderr[-3000:]
    text = md.read_text()
    assert "QUICK MODE" in text and "## Scaling curves" in text
    entries = {e["slug"]: e for e in curves.curve_entries(json.loads(out.read_text())["results"])}
    assert set(entries) == set(SLUGS)
    for slug in SLUGS:
        c = entries[slug]["curve"]
        png = figs / f"bench_{slug}.png"
        assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and png.stat().st_size > 5000
        assert f"](fig/bench_{slug}.png)" in text
        assert len(c["ours"]) == len(c["x"]) == 2 and all(v > 0 for v in c["ours"])
        assert all(v is not None and v >= 0 for v in c["ours_mb"])
        # one table row per size, under the curve's heading
        section = text.split(f"### {entries[slug]['name']}")[1].split("###")[0]
        rows = [ln for ln in section.splitlines() if ln.startswith("| ") and not ln.startswith(f"| {c['x_name']}")]
        assert [float(r.split("|")[1]) for r in rows] == [float(x) for x in c["x"]]
    for slug in ("placement_bases", "placement_length", "gmr_samples", "gmr_components"):
        assert all(v > 0 for v in entries[slug]["curve"]["peer"])  # the peer ran beside ours
    # more candidates cost more robot-steps, and the quick run did not touch the real report
    assert "robot-steps per point" in entries["placement_bases"]["curve"]["notes"]
    assert "QUICK MODE" not in (ROOT / "BENCHMARKS.md").read_text()


def test_markdown_renders_a_curve_without_a_peer(tmp_path):
    entry = {
        "name": "x vs y",
        "slug": "xy",
        "curve": {
            "x_name": "n",
            "x": [1, 10],
            "unit": "s",
            "ours": [0.5, 2.0],
            "peer": None,
            "ours_name": "a",
            "peer_name": "b",
            "ours_mb": [1.0, 3.0],
            "peer_mb": None,
            "notes": "n",
            "log_x": True,
        },
    }
    figs = curves.write_figures([{"entries": [entry]}], tmp_path / "f")
    lines = curves.markdown([{"entries": [entry]}], figs, tmp_path / "B.md")
    assert "| 1 | 0.5 | - | - | 1 | - |" in lines and "![x vs y](f/bench_xy.png)" in lines
    assert (tmp_path / "f" / "bench_xy.png").stat().st_size > 5000
