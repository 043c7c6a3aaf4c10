"""``+experiment=adaptation`` end to end through the real commands, in miniature: a policy from a plugin
folder against none on the same trial, then ``lfd-aggregate --paired adaptation --baseline none``."""

import csv
import json
import subprocess
import sys

import pytest
from PIL import Image

from lfd import composition

POLICY = '''
from lfd.control.adaptation import Adaptation, AdaptationParams, Command
from lfd.registry import register


class NudgeParams(AdaptationParams):
    dx_mm: float = 0.5
    hold_s: float = 0.2


@register("adaptation", "nudge", params=NudgeParams)
class Nudge(Adaptation):
    """From the grasp on, a small x offset; the reference clock held hold_s shortly before the release."""

    def __call__(self, obs):
        off, rate, c = obs.offset.copy(), 1.0, self.ctx
        if self.state == "idle" and c.t_grasp is not None and obs.tau >= c.t_grasp:
            self.state = "nudged"
            self.event(obs, "nudge")
        if self.state != "idle":
            off[0] = self.params.dx_mm * 1e-3
        if c.t_release is not None and obs.tau >= c.t_release - 0.5 and obs.t - obs.tau < self.params.hold_s:
            if self.state != "holding":
                self.event(obs, "hold")
            self.state, rate = "holding", 0.0
        elif self.state == "holding":
            self.state = "released"
        return Command(offset=off, rate=rate)
'''


def test_the_experiments_sweep_the_policies_robots_scales_and_combinations():
    from omegaconf import OmegaConf

    p = OmegaConf.select(composition.compose(["+experiment=adaptation"], hydra_node=True), "hydra.sweeper.params")
    assert p["adaptation"].split(",")[0] == "none" and len(p["adaptation"].split(",")) >= 2
    assert len(str(p["robot_error.seed"]).split(",")) >= 3 and str(p["replay.displacement.scale"]) == "1,2"
    c = OmegaConf.select(
        composition.compose(["+experiment=adaptation_combos"], hydra_node=True), "hydra.sweeper.params"
    )
    assert c["adaptation"] == p["adaptation"] and c["regressor"] == "gmr,tpgmm"
    assert c["calibration"] == "none,joint_offsets" and len(str(c["robot_error.seed"]).split(",")) >= 3
    # every regressor of the sweep gets what it needs: tpgmm's box frame comes from markers on the box
    for reg in c["regressor"].split(","):
        assert composition.compose(["+experiment=adaptation_combos", f"regressor={reg}"]).markers.box, reg


def test_the_wrench_pair_refuses_a_folder_without_a_replay(tmp_path):
    r = subprocess.run(
        [sys.executable, "-m", "lfd.studies.adaptation_plots", str(tmp_path), str(tmp_path)],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert r.returncode == 2 and "no finished replay stage here" in r.stderr
    assert r.stderr.strip().count("\n") == 0, r.stderr


@pytest.mark.slow
def test_a_plugin_policy_against_none_paired_trial_by_trial(lfd_cli, tmp_path):
    (tmp_path / "plugins").mkdir()
    (tmp_path / "plugins" / "nudge.py").write_text(POLICY)
    sweep = tmp_path / "sweep"
    r = subprocess.run(
        [
            lfd_cli,
            "-m",
            "+experiment=adaptation",
            "scale=smoke",
            "adaptation=none,nudge",
            "robot_error.seed=0",
            "replay.displacement.scale=1",
            "replay.n_trials=1",
            f"cache_dir={tmp_path / 'cache'}",
            f"hydra.sweep.dir={sweep}",
        ],
        cwd=tmp_path,
        capture_output=True,
        text=True,
        timeout=900,
    )
    assert r.returncode == 0, r.stderr[-3000:]
    s = {
        json.loads((sweep / str(i) / "summary.json").read_text())["replay"]["adaptation"]["policy"]: json.loads(
            (sweep / str(i) / "summary.json").read_text()
        )["replay"]
        for i in (0, 1)
    }
    none, nudge = s["none"], s["nudge"]
    assert none["trials"][0]["displacement"] == nudge["trials"][0]["displacement"]  # the same trial
    log = nudge["trials"][0]["adaptation"]
    assert [e["event"] for e in log["events"]] == ["nudge", "hold"] and log["final_offset_mm"][0] == 0.5
    assert 0.15 <= log["clock_held_s"] <= 0.25 and "adaptation" not in none["trials"][0]
    for rep in (none, nudge):  # every trial has the insertion metrics, whatever the policy
        t = rep["trials"][0]
        assert t["peak_force_N"] > 0 and t["wrench_rmse_dtw"]["force_norm_N"] > 0
        assert (t["time_to_seat_s"] is None) == (t["seated_at_s"] is None)
        assert rep["insertion"]["reference_release_s"] > 0 and rep["insertion"]["peak_force_N"]["n"] == 1
    job = {"none": None, "nudge": None}
    for i in (0, 1):
        job[json.loads((sweep / str(i) / "summary.json").read_text())["replay"]["adaptation"]["policy"]] = sweep / str(
            i
        )
    assert (job["nudge"] / "figures" / "replay_adaptation_path.png").is_file()  # the correction path, policy only
    assert not (job["none"] / "figures" / "replay_adaptation_path.png").exists()

    agg = subprocess.run(
        [lfd_cli + "-aggregate", str(sweep), "--paired", "adaptation", "--baseline", "none"],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert agg.returncode == 0, agg.stderr
    (rec,) = json.loads((sweep / "aggregate_paired.json").read_text())
    assert (rec["a_value"], rec["b_value"], rec["job_pairs"], rec["n"]) == ("nudge", "none", 1, 1)
    assert rec["a"]["successes"] == int(nudge["trials"][0]["success"])
    assert rec["peak_force_N_difference"]["mean"] == pytest.approx(
        nudge["trials"][0]["peak_force_N"] - none["trials"][0]["peak_force_N"]
    )
    fig = sweep / rec["wrench_figure"]
    assert Image.open(fig).size[0] > 1000 and fig.with_suffix(".pdf").is_file()
    assert rec["wrench_figure"] in (sweep / "aggregate_paired.md").read_text()
    with open(sweep / "aggregate_pooled.csv") as fh:
        pooled = {(p["adaptation"], p["metric"]) for p in csv.DictReader(fh)}
    assert {
        ("none", "replay.insertion.peak_force_N.estimate"),
        ("nudge", "replay.insertion.peak_force_N.estimate"),
    } <= pooled
