"""Settings that would exhaust the machine are refused in one line (exit 2) before any stage runs,
through the real ``lfd`` command; the data-dependent limit (samples per GMM component) is checked
by the regressor before fitting."""

from __future__ import annotations

import pytest

from tests.reliability.conftest import SMALL, STAGES3, lfd


def _one_line(r, *fragments):
    lines = [x for x in r.stderr.strip().splitlines() if x.strip()]
    assert len(lines) == 1 and "Traceback" not in r.stderr, r.stderr[-2000:]
    for f in fragments:
        assert f in lines[0], lines[0]
    return lines[0]


@pytest.mark.parametrize(
    "override",
    [
        "replay.n_trials=1000000000",
        "calibration.n_poses=1e9",
        "solver.threads=1e9",
        "regressor.rate_hz=1e9",
        "regressor.rate_hz=1e5",
    ],
)
def test_unbounded_sizes_are_refused_before_running(tmp_path, override):
    run_dir = tmp_path / "run"
    r = lfd(tmp_path, override, *SMALL, STAGES3, f"run_dir={run_dir}", f"cache_dir={tmp_path / 'cache'}", timeout=60)
    assert r.returncode == 2
    _one_line(r, override.split("=")[0], "less than or equal")
    assert not run_dir.exists()


def test_memory_preflight_refuses_a_grid_that_cannot_fit(tmp_path):
    run_dir = tmp_path / "run"
    r = lfd(
        tmp_path,
        "base_optimiser.nx=200",
        "base_optimiser.ny=200",
        "demos.duration=600",
        "regressor.rate_hz=1000",
        "progress=false",
        f"run_dir={run_dir}",
        f"cache_dir={tmp_path / 'cache'}",
        timeout=60,
    )
    assert r.returncode == 2
    _one_line(r, "placement would need about", "GB of memory", "available")
    assert not run_dir.exists()


def test_preflight_estimate_against_given_memory():
    from lfd.composition import compose_checked, discover
    from lfd.errors import ConfigError
    from lfd.limits import preflight

    discover(["plugins"])
    cfg = compose_checked(["+experiment=smoke"])
    est = preflight(cfg, available=16 * 10**9)  # the smoke run fits easily
    assert set(est) == {"regressor", "placement", "replay"} and max(est.values()) < 1e9
    with pytest.raises(ConfigError, match="replay would need about"):
        preflight(cfg.model_copy(update={"replay": cfg.replay.model_copy(update={"n_trials": 10000})}), available=10**9)


def test_too_many_components_for_the_samples_is_one_line(finished_run, tmp_path):
    # 2 trials x 10 s x 125 Hz = 2500 samples: 1000 components are 2.5 samples each
    run_dir = tmp_path / "run"
    r = lfd(
        tmp_path,
        *SMALL,
        "regressor.n_components=1000",
        STAGES3,
        f"run_dir={run_dir}",
        f"cache_dir={finished_run['cache_dir']}",
    )
    assert r.returncode != 0
    line = _one_line(r, "regressor.n_components=1000", "per component", "at most")
    assert "2.5 per component" in line, line


def test_csv_reader_streams_its_rows_into_one_array(tmp_path):
    """A long wide CSV is converted a chunk of rows at a time into one float64 array: the reader's peak
    memory stays within a small multiple of that array (holding every cell as a str would be ~15 times it)."""
    import tracemalloc

    import numpy as np

    from lfd.mocap.readers.csv_export import read_csv

    n, width = 20_000, 13
    path = tmp_path / "long.csv"
    with open(path, "w") as f:
        f.write("time," + ",".join(f"m{k}_{a}" for k in range(4) for a in "xyz") + "\n")
        t = np.arange(n) / 100.0
        np.savetxt(f, np.c_[t, np.random.default_rng(0).normal(0, 0.1, (n, width - 1))], delimiter=",", fmt="%.6f")
    tracemalloc.start()
    try:
        rec = read_csv(path)
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert rec.markers.shape == (n, 4, 3)
    assert peak < 8 * n * width * 8, f"peak {peak / 1e6:.1f} MB for a {n * width * 8 / 1e6:.1f} MB array"
