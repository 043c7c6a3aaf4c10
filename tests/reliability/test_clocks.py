"""Implausible clocks through the real ``lfd`` command: a time column in milliseconds, a C3D whose
POINT:RATE is 1e6 and a CSV whose clock restarts half-way are each refused with one line naming the
file and the configured range (never read as a 9,992 s trial, a 1.2 ms trial or one interleaved trial)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from tests.reliability.conftest import SMALL, lfd


def _rec(finished_run):
    from lfd.mocap.readers.c3d import read_c3d

    rec = read_c3d(finished_run["c3d"][0])
    rec.truth = {}
    return rec


def _ms_csv(rec, path):
    from lfd.mocap.writers import write_wide_csv

    return write_wide_csv(dataclasses.replace(rec, t=rec.t * 1e3, wrench_t=None, wrench=None), path, truth=False)


def _restart_csv(rec, path):
    from lfd.mocap.writers import write_wide_csv

    half = len(rec.t) // 2  # a second take appended: its clock starts again at 0
    t = np.concatenate([rec.t[:half], rec.t[half:] - rec.t[half]])
    return write_wide_csv(dataclasses.replace(rec, t=t, wrench_t=None, wrench=None), path, truth=False)


def _fast_c3d(rec, path):
    import ezc3d

    from lfd.mocap.writers import write_c3d

    write_c3d(dataclasses.replace(rec, wrench_t=None, wrench=None), path, truth=False)
    c = ezc3d.c3d(str(path))
    c["parameters"]["POINT"]["RATE"]["value"] = [1e6]
    c.write(str(path))
    return path


CASES = {
    "ms_csv": (_ms_csv, "csv", ["frame rate 0.12", "time in ms?", "demos.rate_hz in [10, 10000]"]),
    "restart_csv": (_restart_csv, "csv", ["clock restarts at frame", "then 0 s", "split the file"]),
    "fast_c3d": (_fast_c3d, "c3d", ["frame rate 1e+06 Hz", "demos.rate_hz in [10, 10000]"]),
}


@pytest.mark.parametrize("case", sorted(CASES))
def test_implausible_clock_is_refused_in_one_line(finished_run, tmp_path, case):
    make, fmt, fragments = CASES[case]
    bad = make(_rec(finished_run), tmp_path / f"bad.{fmt}")
    run_dir = tmp_path / "run"
    r = lfd(
        tmp_path,
        f"demos={fmt}",
        f"demos.path={bad}",
        *SMALL[4:],
        "stages=[demos,filter,regressor]",
        f"run_dir={run_dir}",
        f"cache_dir={finished_run['cache_dir']}",
    )
    lines = [x for x in r.stderr.strip().splitlines() if x.strip()]
    assert r.returncode == 1 and len(lines) == 1 and "Traceback" not in r.stderr, r.stderr[-2000:]
    assert str(bad) in lines[0]
    for f in fragments:
        assert f in lines[0], lines[0]
    assert not (run_dir / "summary.json").exists()


def test_duration_range_is_configurable(finished_run, tmp_path):
    # the same 10 s recording: accepted by default, refused when 20 s is the shortest plausible trial
    from lfd.mocap.writers import write_wide_csv

    good = write_wide_csv(
        dataclasses.replace(_rec(finished_run), wrench_t=None, wrench=None), tmp_path / "ok.csv", truth=False
    )
    r = lfd(
        tmp_path,
        "demos=csv",
        f"demos.path={good}",
        "demos.duration_s=[20,600]",
        "stages=[demos]",
        f"run_dir={tmp_path / 'run'}",
        "progress=false",
    )
    lines = [x for x in r.stderr.strip().splitlines() if x.strip()]
    assert r.returncode == 1 and len(lines) == 1, r.stderr[-2000:]
    assert "duration 9.99" in lines[0] and "demos.duration_s in [20, 600] s" in lines[0], lines[0]
    r = lfd(
        tmp_path, "demos=csv", f"demos.path={good}", "stages=[demos]", f"run_dir={tmp_path / 'run2'}", "progress=false"
    )
    assert r.returncode == 0, r.stderr[-2000:]


def test_small_jitter_is_not_a_restart():
    from lfd.mocap.clock import check_clock
    from lfd.types import MarkerRecording

    t = np.arange(1200) / 120.0
    t[[500, 501]] = t[[501, 500]]  # two swapped frames: the filter's timestamp repair sorts them
    rec = MarkerRecording("x", t, ["a"], np.zeros((1200, 1, 3)))
    assert check_clock(rec, (1, 3600), (10, 10000)) is rec
