"""The replay's config keys renamed from the box's names to the generic ones (issue 29): a user's old key is
refused in one line naming the new one (command line, config file, Python), a finished run's saved config
is read under today's names."""

from __future__ import annotations

import subprocess

import pytest
from pydantic import ValidationError

from lfd.composition import compose_checked
from lfd.errors import ConfigError
from lfd.sim.config import ReplayConfig, Situations
from lfd.summary_keys import CONFIG_RENAMED, upgrade


def _lfd(lfd_cli, cwd, *args):
    return subprocess.run([lfd_cli, *args], cwd=cwd, capture_output=True, text=True, timeout=120)


def test_the_command_refuses_an_old_key_in_one_line_naming_the_new_one(lfd_cli, tmp_path):
    conf = tmp_path / "conf" / "replay"
    conf.mkdir(parents=True)
    (conf / "old.yaml").write_text("box_nominal: seat\n")  # a project's config file written before the rename
    for args, old, new in (  # each way a key reaches the command: an override, a sweep, a config file
        (["replay.box_nominal=seat"], "replay.box_nominal", "replay.held_nominal"),
        (
            ["-m", "replay.situations.receptacle_mm=0,50"],
            "replay.situations.receptacle_mm",
            "replay.situations.fixed_mm",
        ),
        (["replay=old"], "replay.box_nominal", "replay.held_nominal"),
    ):
        r = _lfd(lfd_cli, tmp_path, *args, f"run_dir={tmp_path / 'run'}")
        assert r.returncode == 2, r.stderr
        assert r.stderr.strip() == f"lfd: config error: {old} was renamed {new} (issue 29)", r.stderr
    for old, new in CONFIG_RENAMED.items():  # every old key, through the same validation in process
        with pytest.raises(ConfigError) as e:
            compose_checked([f"{old}=10"])
        assert str(e.value) == f"config error: {old} was renamed {new} (issue 29)"
    assert not (tmp_path / "run").exists()  # refused before any work


def test_the_new_keys_are_read_and_an_old_runs_saved_config_upgrades():
    cfg = compose_checked(
        ["replay.held_nominal=seat", "replay.situations.held_mm=5", "replay.situations.held_yaw_deg=10"]
        + ["replay.situations.fixed_mm=50", "replay.situations.fixed_yaw_deg=15"]
    )
    assert cfg.replay.held_nominal == "seat" and cfg.replay.situations.held_mm == 5
    assert (cfg.replay.situations.fixed_mm, cfg.replay.situations.fixed_yaw_deg) == (50, 15)
    with pytest.raises(ValidationError, match=r"replay.box_nominal was renamed replay.held_nominal \(issue 29\)"):
        ReplayConfig(box_nominal="grasp")  # the Python API (lfd.replay_trial(replay={...})) says the same
    fixed = r"replay.situations.receptacle_mm was renamed replay.situations.fixed_mm \(issue 29\)"
    with pytest.raises(ValidationError, match=fixed):
        ReplayConfig(situations={"receptacle_mm": 50})
    with pytest.raises(ValidationError, match=fixed):
        Situations(receptacle_mm=50)  # the section on its own too
    saved = {"replay": {"box_nominal": "grasp", "situations": {"box_mm": 20.0, "box_yaw_deg": 15.0}}}
    saved["replay"]["situations"] |= {"receptacle_mm": 50.0, "receptacle_yaw_deg": 10.0}
    rep = ReplayConfig(**upgrade(saved, CONFIG_RENAMED)["replay"])  # a stage manifest's config (lfd.studies.robots)
    assert (rep.held_nominal, rep.situations.held_mm, rep.situations.held_yaw_deg) == ("grasp", 20.0, 15.0)
    assert (rep.situations.fixed_mm, rep.situations.fixed_yaw_deg) == (50.0, 10.0)
    assert saved["replay"]["box_nominal"] == "grasp"  # the caller's dict as it was
