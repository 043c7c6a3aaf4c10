"""``lfd-aggregate`` on a multirun that did not go well: a crashed job is a row marked failed, a
damaged job file is one line naming the job, and markdown characters in values cannot break the
table."""

from __future__ import annotations

import csv
import re
import shutil
import subprocess
from pathlib import Path

from tests.reliability.conftest import LFD


def aggregate(folder: Path) -> subprocess.CompletedProcess:
    return subprocess.run([LFD + "-aggregate", str(folder)], capture_output=True, text=True, timeout=120)


def _job(sweep: Path, n: int, finished_run, overrides: list[str], summary: bool = True) -> Path:
    job = sweep / str(n)
    (job / ".hydra").mkdir(parents=True)
    (job / ".hydra" / "overrides.yaml").write_text("".join(f"- {o}\n" for o in overrides))
    if summary:
        shutil.copy(finished_run["run_dir"] / "summary.json", job / "summary.json")
    return job


def test_a_crashed_job_is_a_failed_row(finished_run, tmp_path):
    sweep = tmp_path / "multirun"
    _job(sweep, 0, finished_run, ["regressor.n_components=4"])
    _job(sweep, 1, finished_run, ["regressor.n_components=400"], summary=False)  # it crashed: no summary
    _job(sweep, 2, finished_run, ["regressor.n_components=6"])
    r = aggregate(sweep)
    assert r.returncode == 0, r.stderr
    with open(sweep / "aggregate.csv") as f:
        rows = list(csv.DictReader(f))
    assert [row["job"] for row in rows] == ["0", "1", "2"]
    assert [row["status"] for row in rows] == ["ok", "failed (no summary.json)", "ok"]
    assert rows[1]["regressor.n_components"] == "400" and rows[1]["regressor.rmse_vs_demos.pos_mm"] == ""
    assert "failed (no summary.json)" in (sweep / "aggregate.md").read_text()


def test_malformed_summary_or_overrides_is_one_line_naming_the_job(finished_run, tmp_path):
    cases = {
        "summary-not-an-object": ("summary.json", "[1, 2]\n"),
        "summary-not-json": ("summary.json", "{oops\n"),
        "overrides-not-yaml": (".hydra/overrides.yaml", "- a=1\n  - : [\n"),
        "overrides-not-strings": (".hydra/overrides.yaml", "- 3\n- {a: 1}\n"),
    }
    for name, (rel, text) in cases.items():
        sweep = tmp_path / name
        _job(sweep, 0, finished_run, ["seed=0"])
        bad = _job(sweep, 1, finished_run, ["seed=1"])
        (bad / rel).write_text(text)
        r = aggregate(sweep)
        lines = r.stderr.strip().splitlines()
        assert r.returncode == 2 and len(lines) == 1 and "Traceback" not in r.stderr, (name, r.stderr)
        assert str(bad / rel) in lines[0], (name, lines[0])


def test_markdown_characters_in_values_are_escaped(finished_run, tmp_path):
    sweep = tmp_path / "multirun"
    _job(sweep, 0, finished_run, ["demos.path=data/a|b/*.c3d"])
    _job(sweep, 1, finished_run, ["demos.path=data/<x>_`y`/[z].c3d"])
    r = aggregate(sweep)
    assert r.returncode == 0, r.stderr
    header, rule, *rows = (sweep / "aggregate.md").read_text().splitlines()
    cells = lambda line: re.split(r"(?<!\\)\|", line)  # noqa: E731 (split at unescaped pipes)
    assert all(len(cells(row)) == len(cells(header)) for row in rows), rows
    assert r"data/a\|b/\*.c3d" in rows[0]
    assert r"data/\<x\>\_\`y\`/\[z\].c3d" in rows[1]
