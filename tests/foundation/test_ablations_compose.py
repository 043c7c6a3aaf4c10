"""Ablations compose: experiments work with any implementation of the groups they do not fix, size
presets (``scale``) and studies (``experiment``) are separate choices, ``~key`` deletions pass the
pre-check, and a project's own ``conf/`` is searched."""

import json
import subprocess

import pytest
import yaml

from lfd import composition, registry
from lfd.app import preflight
from lfd.argv import expand_sweeps
from lfd.composition import CONF_DIR, compose_checked
from lfd.errors import ConfigError
from tests.reliability.conftest import LFD, lfd

EXPERIMENTS = sorted(p.stem for p in (CONF_DIR / "experiment").glob("*.yaml"))
SCALES = sorted(p.stem for p in (CONF_DIR / "scale").glob("*.yaml"))


def _yaml(path):
    raw = yaml.safe_load(path.read_text()) or {}
    raw.pop("defaults", None)
    return raw


def _fields(kind, name):
    return set(registry.get(kind, name).params.model_fields)


@pytest.mark.parametrize(
    "path",
    sorted((CONF_DIR / "experiment").glob("*.yaml")) + sorted((CONF_DIR / "scale").glob("*.yaml")),
    ids=lambda p: f"{p.parent.name}/{p.stem}",
)
def test_a_preset_sets_only_keys_every_implementation_has(path):
    """What an experiment or a size preset sets in a group must exist in every implementation of
    that group (else ``regressor=promp`` with it fails): implementation-only values belong in
    conf/scale/<group>/<preset>_<implementation>.yaml."""
    composition.discover(["plugins"])
    raw = _yaml(path)
    sweeps = (raw.pop("hydra", None) or {}).get("sweeper", {}).get("params", {}) or {}
    keys = [(k, sub) for k, v in raw.items() if k in registry.KINDS for sub in (v or {})]
    keys += [tuple(k.split(".", 1)) for k in sweeps if "." in k and k.split(".")[0] in registry.KINDS]
    # a preset that pins a group's implementation (``override /demos: synthetic``) composes with that one only
    pinned = {
        k.split("/", 1)[1]: v
        for d in (yaml.safe_load(path.read_text()) or {}).get("defaults") or []
        if isinstance(d, dict)
        for k, v in d.items()
        if k.startswith("override /")
    }
    not_common = [
        f"{kind}.{sub} (not in {kind}={name})"
        for kind, sub in keys
        for name in ([pinned[kind]] if kind in pinned else registry.entries(kind))
        if sub not in _fields(kind, name)
    ]
    assert not_common == []


def test_implementation_values_of_a_preset_name_a_real_implementation():
    composition.discover(["plugins"])
    files = sorted((CONF_DIR / "scale").glob("*/*.yaml"))
    assert {f.parent.name for f in files} >= {"demos", "base_optimiser", "regressor"}
    for f in files:
        preset, _, impl = f.stem.partition("_")
        assert preset in SCALES, f
        assert set(_yaml(f)) <= _fields(f.parent.name, impl), f


def test_smoke_sizes_reach_every_regressor_and_stay_off_others():
    assert compose_checked(["+experiment=paper", "regressor=promp"]).regressor.name == "promp"
    for reg in ("gmr", "promp", "baseline", "dmp"):
        cfg = compose_checked(["+experiment=smoke", f"regressor={reg}"])
        assert cfg.regressor.name == reg and cfg.regressor.figures is False
        assert (cfg.demos.n_trials, cfg.base_optimiser.nx, cfg.solver.compile, cfg.replay.n_trials) == (2, 3, False, 2)
    # the smoke size leaves K alone (the default, not the paper's 16)
    assert compose_checked(["+experiment=smoke"]).regressor.n_components == compose_checked([]).regressor.n_components


def test_scale_and_study_are_separate_choices():
    cfg = compose_checked(["+experiment=calibration", "scale=smoke"])
    # the study's own value wins over the preset's, the preset sizes the rest
    assert cfg.replay.n_trials == 12 and cfg.demos.n_trials == 2 and cfg.base_optimiser.nx == 3
    # the paper's sizes are the default's but for K (16 against 32, docs/regressors.md)
    cfg = compose_checked(["scale=paper"])  # the paper's sizes, most of them the models' defaults
    assert (
        cfg.demos.n_trials,
        cfg.regressor.n_components,
        cfg.base_optimiser.nx,
        cfg.base_optimiser.ny,
        cfg.replay.n_trials,
    ) == (4, 16, 10, 10, 30)
    paper, default = cfg.model_dump(), compose_checked([]).model_dump()
    assert (paper["regressor"].pop("n_components"), default["regressor"].pop("n_components")) == (16, 32)
    assert paper == default
    # every job of the study's sweep, at the smoke size
    preflight(["-m", "+experiment=regressors", "scale=smoke"])
    with pytest.raises(ConfigError, match="scale=huge: unknown option; available: default, paper, smoke"):
        compose_checked(["scale=huge"])


def test_deletions_pass_the_precheck_as_hydra_reads_them():
    assert expand_sweeps(["~replay.workers", "~replay.n_trials=2", "seed=1,2"]) == [
        ["~replay.workers", "~replay.n_trials=2", "seed=1"],
        ["~replay.workers", "~replay.n_trials=2", "seed=2"],
    ]
    preflight(["+experiment=smoke", "~replay.n_trials=2", "~replay.workers"])
    with pytest.raises(ConfigError, match="is 2 and not 3"):
        preflight(["+experiment=smoke", "~replay.n_trials=3"])
    with pytest.raises(
        ConfigError,
        match=r"^config error: ~regressor: every run needs a regressor; pick one with "
        r"regressor=NAME \(available: baseline, dmp, gmr, oracle, promp",
    ):
        preflight(["~regressor"])


def test_deletions_through_the_cli(tmp_path):
    cache = f"cache_dir={tmp_path / 'cache'}"
    r = lfd(tmp_path, "+experiment=smoke", "~replay.n_trials=3", "stages=[demos]", cache)
    assert r.returncode == 2 and r.stderr.strip().count("\n") == 0, r.stderr
    assert "replay.n_trials" in r.stderr and "is 2 and not 3" in r.stderr
    r = lfd(
        tmp_path,
        "+experiment=smoke",
        "~replay.n_trials=2",
        "~demos.plot",
        "stages=[demos]",
        cache,
        f"run_dir={tmp_path / 'run'}",
        "progress=false",
    )
    assert r.returncode == 0, r.stderr[-2000:]
    assert (tmp_path / "run" / "summary.json").is_file()


def _project(tmp_path):
    """A project folder whose conf/ holds an experiment and a marker layout lfd does not ship."""
    (tmp_path / "conf" / "experiment").mkdir(parents=True)
    (tmp_path / "conf" / "experiment" / "one_demo.yaml").write_text(
        "# @package _global_\ndefaults:\n  - override /scale: smoke\ndemos:\n  n_trials: 1\n"
    )
    (tmp_path / "conf" / "markers").mkdir()
    (tmp_path / "conf" / "markers" / "lab.yaml").write_text("finger_marker_offset: 0.013\n")
    return tmp_path


def test_a_projects_own_conf_is_searched_from_its_folder(tmp_path):
    proj = _project(tmp_path / "proj")
    r = lfd(
        proj,
        "+experiment=one_demo",
        "markers=lab",
        "stages=[demos]",
        f"cache_dir={tmp_path / 'cache'}",
        f"run_dir={tmp_path / 'run'}",
        "progress=false",
    )
    assert r.returncode == 0, r.stderr[-2000:]
    s = json.loads((tmp_path / "run" / "summary.json").read_text())
    assert s["demos"]["n_trials"] == 1
    # elsewhere the experiment does not exist: one line listing what does
    r = lfd(tmp_path, "+experiment=one_demo", "stages=[demos]")
    assert (
        r.returncode == 2
        and "experiment=one_demo: unknown option; available: " in r.stderr
        and "calibration," in r.stderr
    )


def test_config_dir_is_honoured_by_the_precheck(tmp_path):
    proj = _project(tmp_path / "proj")
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    r = subprocess.run(
        [LFD, "--config-dir", str(proj / "conf"), "+experiment=one_demo", "--cfg", "job"],
        cwd=elsewhere,
        capture_output=True,
        text=True,
        timeout=240,
    )
    assert r.returncode == 0, r.stderr[-2000:]
    assert "n_trials: 1" in r.stdout
    # the pre-check composes with it (a bad value in that experiment's config is caught before Hydra)
    r = lfd(elsewhere, "--config-dir", str(proj / "conf"), "+experiment=one_demo", "demos.n_trials=0", "stages=[demos]")
    assert r.returncode == 2 and r.stderr.startswith("lfd: config error: demos.n_trials=0"), r.stderr


def test_a_project_file_shadowing_lfds_is_refused(tmp_path):
    (tmp_path / "conf" / "experiment").mkdir(parents=True)
    (tmp_path / "conf" / "experiment" / "smoke.yaml").write_text("# @package _global_\nseed: 3\n")
    r = lfd(tmp_path, "+experiment=smoke", "stages=[demos]")
    assert r.returncode == 2 and "experiment/smoke.yaml" in r.stderr and "another name" in r.stderr
    assert r.stderr.strip().count("\n") == 0
