"""The ``lfd`` console script end to end: config errors, plugins from plugins/, multirun launchers."""

import json
import subprocess
import sys

import pytest

from tests.foundation.plugin_src import TINY_DEMOS


@pytest.fixture
def lab(tmp_path):
    """A researcher's working folder with a plugin in ./plugins (the default plugin_dirs)."""
    (tmp_path / "plugins").mkdir()
    (tmp_path / "plugins" / "tiny_demos.py").write_text(TINY_DEMOS)
    return tmp_path


def _lfd(lfd_cli, cwd, *args, timeout=240):
    return subprocess.run([lfd_cli, *args], cwd=cwd, capture_output=True, text=True, timeout=timeout)


@pytest.mark.parametrize(
    "override, message",
    [
        ("demos.scal=2", "config error: demos.scal=2: unknown key; allowed keys: n, name, scale"),
        ("demos.n=abc", 'config error: demos.n="abc": Input should be a valid integer'),
        ("demos.n=0", "config error: demos.n=0: Input should be greater than or equal to 1"),
        ("demos=nope", "config error: demos=nope: unknown option; available: "),
        ("task.clearance=-0.001", "config error: task.clearance=-0.001: Input should be greater than or equal to 0"),
        ("task.clearence=0.001", "config error: task.clearence=0.001: unknown key; allowed keys: "),
        ("seed=-1", "config error: seed=-1: Input should be greater than or equal to 0"),
        ("stages=[demos,flter]", "config error: stages.1=\"flter\": Input should be 'demos', 'filter'"),
    ],
)
def test_config_errors_are_one_line_with_exit_code_2(lfd_cli, lab, override, message):
    r = _lfd(lfd_cli, lab, "demos=tiny", "stages=[demos]", override)
    assert r.returncode == 2, r.stderr
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1, r.stderr
    assert message in lines[0]
    if override == "demos=nope":
        assert "tiny" in lines[0] and "plugins/" in lines[0]
    assert not (lab / "outputs").exists(), "nothing runs before the config is valid"


def test_a_run_writes_summary_and_artefacts(lfd_cli, lab):
    r = _lfd(lfd_cli, lab, "demos=tiny", "demos.n=4", "stages=[demos]", "run_dir=out")
    assert r.returncode == 0, r.stderr
    s = json.loads((lab / "out/summary.json").read_text())
    assert s["demos"]["n"] == 4 and s["stages"]["demos"]["seconds"] >= 0
    assert len(list((lab / "out/artefacts/demos").glob("*/recordings.000.npz"))) == 1
    again = _lfd(lfd_cli, lab, "demos=tiny", "demos.n=4", "stages=[demos]", "run_dir=out")
    assert "demos        cached" in again.stdout
    assert json.loads((lab / "out/summary.json").read_text())["demos"] == s["demos"]
    # Hydra's record stays in the run folder: no outputs/<date>/<time>/ here, the log of both commands
    # (stage lines and table) in out/app.log, each command's composed config in its own .hydra/<stamp>/
    assert not (lab / "outputs").exists()
    log = (lab / "out/app.log").read_text()
    assert log.count("run directory:") == 2 and "demos        running" in log and "demos        cached" in log
    records = sorted((lab / "out/.hydra").iterdir())
    assert len(records) == 2 and all((d / "overrides.yaml").is_file() for d in records)


def _multirun_summaries(lab):
    files = sorted(lab.glob("multirun/*/*/*/summary.json"))
    return {json.loads(f.read_text())["demos"]["n"]: json.loads(f.read_text()) for f in files}


@pytest.mark.slow
def test_joblib_multirun_sees_plugins_in_workers(lfd_cli, lab):
    r = _lfd(lfd_cli, lab, "-m", "hydra/launcher=parallel", "demos=tiny", "demos.n=2,3", "stages=[demos]")
    assert r.returncode == 0, r.stderr[-2000:]
    assert "Joblib" in r.stdout + r.stderr
    runs = _multirun_summaries(lab)
    assert set(runs) == {2, 3}
    # the aggregation command gathers the jobs into one table, swept override first
    sweep = next(lab.glob("multirun/*/*"))
    agg = subprocess.run(
        [lfd_cli + "-aggregate", str(sweep), "--metrics", "demos.n", "demos.mean", "--plot", "demos.n"],
        capture_output=True,
        text=True,
    )
    assert agg.returncode == 0, agg.stderr
    header, *rows = [r.split(",") for r in (sweep / "aggregate.csv").read_text().splitlines()]
    assert header[:2] == ["job", "demos.n"] and header.count("demos.n") == 1 and "demos.mean" in header
    assert "demos" not in header and "stages" not in header, "overrides equal in every job are not columns"
    n, mean = header.index("demos.n"), header.index("demos.mean")
    assert sorted(r[n] for r in rows) == ["2", "3"] and all(r[mean] for r in rows)
    assert (sweep / "aggregate.png").stat().st_size > 1000


@pytest.mark.slow
def test_submitit_local_multirun(lfd_cli, lab):
    r = _lfd(lfd_cli, lab, "-m", "hydra/launcher=local", "demos=tiny", "demos.n=2,5", "stages=[demos]")
    assert r.returncode == 0, r.stderr[-2000:]
    assert set(_multirun_summaries(lab)) == {2, 5}


def test_multirun_with_a_bad_value_fails_before_launching(lfd_cli, lab):
    r = _lfd(lfd_cli, lab, "-m", "demos=tiny", "demos.n=2,-1", "stages=[demos]")
    assert r.returncode == 2 and "demos.n=-1" in r.stderr
    assert not (lab / "multirun").exists()


def test_missing_config_folder_is_one_line(lfd_cli, tmp_path):
    import os

    r = subprocess.run(
        [lfd_cli],
        cwd=tmp_path,
        capture_output=True,
        text=True,
        timeout=60,
        env={**os.environ, "LFD_CONF_DIR": str(tmp_path / "nowhere")},
    )
    assert r.returncode == 2 and r.stderr.count("\n") == 1
    assert "nowhere: no config.yaml; install lfd editable" in r.stderr


def test_a_config_error_is_found_without_importing_the_numerics(tmp_path):
    # A typo is answered from the configs and the models alone: torch and scipy.stats (~2 s of
    # imports together) are loaded by the stages that compute, not by the pre-flight.
    code = (
        "import sys\n"
        "sys.argv = ['lfd', 'demos.n_trialz=2']\n"
        "from lfd.app import main\n"
        "try:\n    main()\nexcept SystemExit as e:\n    code = e.code\n"
        "heavy = sorted(m for m in ('torch', 'scipy.stats', 'mujoco') if m in sys.modules)\n"
        "print(code, heavy)\n"
    )
    r = subprocess.run([sys.executable, "-c", code], cwd=tmp_path, capture_output=True, text=True, timeout=120)
    assert r.stdout.strip() == "2 []", (r.stdout, r.stderr)
    assert "demos.n_trialz=2: unknown key" in r.stderr
