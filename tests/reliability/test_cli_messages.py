"""What a new user types first: ``lfd --help`` lists the groups and their options (without importing the
pipeline), ``lfd --describe KEY`` prints a key's description and unit, a typo'd key gets "did you mean",
and the command lines Hydra answers at length end in one line."""

from __future__ import annotations

import os
import sys

import pytest

from lfd import cli_help
from lfd.composition import CONF_DIR
from tests.reliability.conftest import lfd
from tests.reliability.test_ownership import DEMOS, one_line


def test_help_lists_groups_and_options_without_the_pipelines_imports(tmp_path):
    (tmp_path / "plugins").mkdir()
    (tmp_path / "plugins" / "mine.py").write_text(
        "from lfd.mocap.filters import FilterParams, KabschFilter\nfrom lfd.registry import register\n\n"
        "@register('filter', 'mine', FilterParams)\nclass Mine(KabschFilter):\n    pass\n"
    )
    r = lfd(tmp_path, "--help", timeout=120)
    assert r.returncode == 0, r.stderr
    rows = {line.split()[0]: line for line in r.stdout.splitlines() if line.startswith("  ") and line.split()}
    assert "joint_impedance*" in rows["controller"] and "cartesian_impedance" in rows["controller"]
    assert "gmr*" in rows["regressor"] and "tpgmm" in rows["regressor"] and "smoke" in rows["experiment"]
    assert "box_in_box*" in rows["task"] and "peg_in_hole" in rows["task"] and "mine" in rows["filter"], (
        "sections and ./plugins/ listed too"
    )
    assert "--describe" in r.stdout and "Powered by Hydra" not in r.stdout
    # the options are read from the sources: nothing heavy is imported for --help
    code = (
        "import sys; from lfd import cli_help; from lfd.composition import CONF_DIR; "
        "cli_help.help_text([CONF_DIR], []); "
        "print(sorted(m for m in ('torch', 'mujoco', 'lfd.stages', 'scipy.stats') if m in sys.modules))"
    )
    out = os.popen(f'{sys.executable} -c "{code}"').read().strip()
    assert out == "[]", out


def test_describe_prints_description_and_unit():
    from lfd import registry

    registry.load_builtins()
    line = cli_help.describe("controller.stiffness", [], CONF_DIR)
    assert line.startswith("controller.stiffness (controller=joint_impedance): list[float] | None = None")
    assert "[unit: N*m/rad]" in line
    assert "(controller=cartesian_impedance)" in cli_help.describe(
        "controller.pos_stiffness", ["controller=cartesian_impedance"], CONF_DIR
    )
    with pytest.raises(Exception, match=r"no key 'stifness' \(did you mean stiffness\?\)"):
        cli_help.describe("controller.stifness", [], CONF_DIR)


def test_a_typod_key_gets_did_you_mean(tmp_path):
    one_line(
        lfd(tmp_path, "controller.stifness=[1,1,1,1,1,1,1]", "stages=[demos]"),
        "controller.stifness",
        "unknown key; allowed keys:",
        "; did you mean stiffness?",
    )


@pytest.mark.parametrize(
    "args, fragments",
    [
        (["experiment=smoke"], ["experiment=smoke", "+experiment=smoke"]),
        (["-m", "seed=0,1", "--cfg", "hydra"], ["-m and --cfg", "drop -m"]),
        (["-m", "hydra/launcher=slurm", "seed=0,1"], ["hydra/launcher=slurm", "no SLURM", "parallel"]),
        (["--cfg", "job", "controller.stifness=1"], ["controller.stifness", "did you mean stiffness"]),
    ],
    ids=["experiment-without-plus", "multirun-and-cfg", "slurm-without-slurm", "cfg-job-typo"],
)
def test_hydras_long_answers_are_one_line(tmp_path, args, fragments):
    r = lfd(tmp_path, *args, "stages=[demos]", timeout=240, env={"PATH": "/usr/bin:/bin"})
    one_line(r, *fragments)
    assert not (tmp_path / "outputs").exists() and not (tmp_path / "multirun").exists()


def test_the_runs_log_keeps_the_stage_lines_and_the_table(tmp_path):
    run = tmp_path / "run"
    r = lfd(tmp_path, *DEMOS, f"run_dir={run}", "progress=false")
    assert r.returncode == 0, r.stderr[-2000:]
    # a run_dir= run is Hydra's folder too: its log is <run_dir>/app.log, nothing under ./outputs
    assert not (tmp_path / "outputs").exists()
    log = (run / "app.log").read_text()
    assert "[lfd] demos" in log and "done in" in log and f"run directory: {run}" in log, log[-2000:]
