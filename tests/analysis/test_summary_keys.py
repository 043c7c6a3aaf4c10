"""The analysis keys renamed from the box's names to the generic ones (issue 29): today's runs write the new
keys, and every reader of finished runs reads a summary.json written before the rename under them."""

from __future__ import annotations

import ast
import csv
import json
import re
from pathlib import Path

import pytest

import lfd
from lfd.analysis.outcomes_md import outcomes_md
from lfd.studies import aggregate, generalisation, readme_table
from lfd.summary_keys import CONFIG_RENAMED, RENAMED, current_key, upgrade

OLD = Path(__file__).with_name("data") / "summary_before_rename.json"  # an excerpt of a real run, as written
LFD = Path(lfd.__file__).parent


def test_a_summary_written_before_the_rename_is_read_under_the_new_keys(tmp_path, capsys):
    old = json.loads(OLD.read_text())
    was = old["analysis"]["seating_bias"]["box_bias"]
    assert "landing_box_x_mm" in old["analysis"]["per_trial"] and "held_bias" not in old["analysis"]["seating_bias"]
    job = tmp_path / "sweep" / "0"
    (job / ".hydra").mkdir(parents=True)
    (job / ".hydra" / "overrides.yaml").write_text("- seed=0\n")
    (job / "summary.json").write_text(OLD.read_text())

    # lfd.load_run
    s = lfd.load_run(job).summary
    assert s["analysis"]["seating_bias"]["held_bias"] == was and "box_bias" not in s["analysis"]["seating_bias"]
    assert s["analysis"]["per_trial"]["landing_held_y_mm"] == old["analysis"]["per_trial"]["landing_box_y_mm"]

    # lfd-aggregate: a metric asked for by its old name or its new one, the pooled landing signature
    old_key, new_key = "analysis.seating_bias.box_bias.y_mm.estimate", "analysis.seating_bias.held_bias.x_mm.estimate"
    assert aggregate.main([str(tmp_path / "sweep"), "--metrics", "replay.success_rate", old_key, new_key]) == 0
    with open(tmp_path / "sweep" / "aggregate.csv") as fh:
        (row,) = list(csv.DictReader(fh))
    assert float(row["analysis.seating_bias.held_bias.y_mm.estimate"]) == pytest.approx(
        was["y_mm"]["estimate"], rel=1e-3
    )
    assert float(row[new_key]) == pytest.approx(was["x_mm"]["estimate"], rel=1e-3)
    (pooled,) = json.loads((tmp_path / "sweep" / "aggregate_outcomes.json").read_text())
    land = pooled["outcomes"]["landing"]["mx_gives_side_y"]["all"]  # reads landing_held_y_mm of the old table
    assert land["n"] > 0 and land["estimate"] is not None

    # the README's stage table generator
    capsys.readouterr()
    assert readme_table.main([str(job)]) == 0
    assert f"held bias at seating y {was['y_mm']['estimate']:+.2f} mm" in capsys.readouterr().out


LABELS = Path(__file__).with_name("data") / "summary_before_issue29_labels.json"  # a smoke run's, as written
# the situations summary in the shape lfd wrote it before issue 29 (lfd/sim/situations.py at 441e888)
OLD_SITUATIONS = {
    "box_mm": 20.0,
    "box_yaw_deg": 15.0,
    "receptacle_mm": 0.0,
    "receptacle_yaw_deg": 0.0,
    "regressor": "tpgmm",
    "perception": {
        "mode": "blind",
        "box": "the true frame (observe=false)",
        "receptacle": "the true frame (observe=false)",
        "reference": "fixed in {R} (does not use the box); re-solved at the observed base",
        "label": "box, not the displacement; does not use the box",
    },
    "box_obs_err_mm_mean": 1.5,
    "trials": [
        {"trial": 0, "box_mm": [12.0, -16.0], "box_yaw_deg": 15.0, "receptacle_mm": [0.0, 0.0]}
        | {"receptacle_yaw_deg": 0.0, "within_demonstrated": True, "box_obs_err_mm": 1.0, "box_obs_err_deg": 0.5}
        | {"feasible": True, "success": True, "in_hand_mm": 0.4},
        {"trial": 1, "box_mm": [-20.0, 0.0], "box_yaw_deg": -15.0, "receptacle_mm": [0.0, 0.0]}
        | {"receptacle_yaw_deg": 0.0, "within_demonstrated": True, "box_obs_err_mm": 2.0, "box_obs_err_deg": 0.7}
        | {"feasible": False},
    ],
}
# the demonstrated displacement's block (replay.displacement with distribution=demonstrated) as it was written
OLD_DEMONSTRATED = {"box_offset_mm": 3.0, "box_deg": 5.0, "box_spread_mm": 25.0, "box_spread_deg": 20.0}


def test_a_summary_with_the_replays_old_keys_and_contact_labels_is_read_under_the_new_ones(tmp_path):
    old = json.loads(LABELS.read_text())
    assert (
        old["replay"]["trials"][0]["gripper_touched_receptacle"] is False
        and "receptacle" in old["replay"]["perception"]
    )
    old["replay"]["situations"] = OLD_SITUATIONS
    old["replay"]["displacement"] = {"distribution": "demonstrated", "demonstrated": OLD_DEMONSTRATED}
    job = tmp_path / "sweep" / "0"
    (job / ".hydra").mkdir(parents=True)
    (job / ".hydra" / "overrides.yaml").write_text("- regressor=tpgmm\n- replay.situations.box_mm=20\n")
    (job / "summary.json").write_text(json.dumps(old))
    s = lfd.load_run(job).summary
    rep, was = s["replay"], old["replay"]
    assert rep["held_nominal"] == was["box_nominal"] and "box_nominal" not in rep
    assert rep["perception"]["held"] == "not observed" and "box" not in rep["perception"]
    pairs = {"held-fixed", "held-table", "pad-held", "gripper-held", "gripper-fixed", "gripper-table"}
    assert pairs <= set(rep["penetration_by_pair_mm"]) and not any("box" in k for k in rep["penetration_by_pair_mm"])
    assert list(rep["penetration_by_pair_mm"].values()) == list(was["penetration_by_pair_mm"].values())  # in place
    assert (
        rep["trials"][1]["penetration_by_pair_mm"]["pad-held"] == was["trials"][1]["penetration_by_pair_mm"]["pad-box"]
    )
    assert (
        s["demos"]["penetration_by_pair_mm"]["held-fixed"] == old["demos"]["penetration_by_pair_mm"]["box-receptacle"]
    )
    sit = rep["situations"]
    assert (sit["held_mm"], sit["held_yaw_deg"], sit["perception"]["held"]) == (
        20.0,
        15.0,
        "the true frame (observe=false)",
    )
    assert sit["trials"][0]["held_mm"] == [12.0, -16.0] and sit["trials"][1]["held_yaw_deg"] == -15.0
    # the names the first pass left (the fixed part's move, the mocap's error, the finger on the fixed part ...)
    assert (sit["trials"][0]["fixed_mm"], sit["trials"][0]["fixed_yaw_deg"]) == ([0.0, 0.0], 0.0)
    assert (sit["trials"][1]["held_obs_err_mm"], sit["trials"][1]["held_obs_err_deg"]) == (2.0, 0.7)
    assert sit["held_obs_err_mm_mean"] == 1.5 and not any("box" in k or "receptacle" in k for k in sit["trials"][0])
    assert rep["gripper_touched_fixed_trials"] == was["gripper_touched_receptacle_trials"]
    assert [t["gripper_touched_fixed"] for t in rep["trials"]] == [
        t["gripper_touched_receptacle"] for t in was["trials"]
    ]
    assert rep["perception"]["fixed"] == was["perception"]["receptacle"] and "receptacle" not in rep["perception"]
    assert rep["displacement"]["demonstrated"] == {
        "held_offset_mm": 3.0,
        "held_deg": 5.0,
        "held_spread_mm": 25.0,
        "held_spread_deg": 20.0,
    }
    # the perception's words: the held part (the label, a grouping key of the generalisation study)
    assert sit["perception"]["fixed"] == "the true frame (observe=false)"
    assert sit["perception"]["label"] == "held part, not the displacement; does not use the held part"
    assert sit["perception"]["reference"] == "fixed in {R} (does not use the held part); re-solved at the observed base"
    assert rep["perception"]["label"] == "blind"
    # lfd-aggregate: a per-pair metric asked for by its old label
    old_key = "replay.penetration_by_pair_mm.box-table"
    assert aggregate.main([str(tmp_path / "sweep"), "--metrics", old_key]) == 0
    with open(tmp_path / "sweep" / "aggregate.csv") as fh:
        (row,) = list(csv.DictReader(fh))
    assert aggregate._overrides(job) == {"regressor": "tpgmm", "replay.situations.held_mm": "20"}  # a sweep's column
    assert float(row["replay.penetration_by_pair_mm.held-table"]) == pytest.approx(
        was["penetration_by_pair_mm"]["box-table"], rel=1e-3
    )
    # the generalisation study's level table
    (table,) = [r for r in generalisation.rows(tmp_path / "sweep") if r["where"] == "inside"]
    assert (table["held_mm"], table["held_yaw_deg"], table["successes"], table["n"], table["infeasible"]) == (
        20.0,
        15.0,
        1,
        1,
        1,
    )
    assert "| held mm | held yaw deg | fixed mm | fixed yaw deg |" in generalisation.markdown([table])
    assert (table["fixed_mm"], table["fixed_yaw_deg"]) == (0.0, 0.0)
    # an old run's label groups with today's: one row for both
    new = tmp_path / "sweep" / "1"
    (new / ".hydra").mkdir(parents=True)
    (new / ".hydra" / "overrides.yaml").write_text("- regressor=tpgmm\n- replay.situations.held_mm=20\n")
    (new / "summary.json").write_text(json.dumps(s))  # the same run under today's keys and labels
    (both,) = [r for r in generalisation.rows(tmp_path / "sweep") if r["where"] == "inside"]
    assert both["observes"] == "held part, not the displacement; does not use the held part"
    assert (both["jobs"], both["n"], both["infeasible"]) == (2, 2, 2)


def test_the_upgrade_moves_old_keys_only_and_keeps_a_new_one():
    assert current_key("analysis.seating_bias.demos_box.z_mm") == "analysis.seating_bias.demos_held.z_mm"
    assert current_key("analysis.seating_bias.box_biased") == "analysis.seating_bias.box_biased"  # a whole name only
    new = {"analysis": {"seating_bias": {"held_bias": 1}}}
    assert upgrade(new) is new  # nothing old: the summary itself
    both = {"analysis": {"seating_bias": {"held_bias": 1, "box_bias": 2}}, "replay": {}}
    assert upgrade(both) == {"analysis": {"seating_bias": {"held_bias": 1}}, "replay": {}}
    assert both["analysis"]["seating_bias"]["box_bias"] == 2  # the caller's dict is left as it was
    # ``*``: each element of a list; a renamed key's name only changes, in its place
    assert (
        current_key("replay.trials.3.penetration_by_pair_mm.pad-box")
        == "replay.trials.3.penetration_by_pair_mm.pad-held"
    )
    assert current_key("replay.box_nominal.x_mm") == "replay.held_nominal.x_mm"
    trials = {"replay": {"trials": [{"penetration_by_pair_mm": {"a": 0, "box-receptacle": 1, "z": 2}}, {}]}}
    assert list(upgrade(trials)["replay"]["trials"][0]["penetration_by_pair_mm"]) == ["a", "held-fixed", "z"]
    assert all(old.rsplit(".", 1)[0] == new.rsplit(".", 1)[0] for old, new in {**RENAMED, **CONFIG_RENAMED}.items())
    assert set(CONFIG_RENAMED.items()) <= set(RENAMED.items())  # the replay's config keys are its summary's too
    # a renamed value: today's words at today's key; any other value and a config's values stay
    sit = {"replay": {"situations": {"perception": {"label": "box + displacement; uses it"}, "fixed_mm": 0.0}}}
    assert upgrade(sit)["replay"]["situations"]["perception"]["label"] == "held part + displacement; uses it"
    assert upgrade(sit, CONFIG_RENAMED) is sit and sit["replay"]["situations"]["perception"]["label"].startswith("box")
    today = {"replay": {"perception": {"label": "held part + displacement; uses it", "fixed": "x"}}}
    assert upgrade(today) is today
    assert current_key("replay.situations.receptacle_yaw_deg") == "replay.situations.fixed_yaw_deg"
    assert current_key("replay.trials.0.gripper_touched_receptacle") == "replay.trials.0.gripper_touched_fixed"


def test_the_analysis_writes_and_says_no_box_name():
    """No string of the analysis stage's modules (its summary keys, the report's wording; docstrings and
    comments aside) names the box: the keys are generic and the prose uses the task's names."""
    files = [*sorted((LFD / "analysis").glob("*.py")), LFD / "stages" / "analysis.py", LFD / "summary_table.py"]
    files.append(LFD / "studies" / "units.py")
    hits = []
    for f in files:
        tree = ast.parse(f.read_text())
        docs = {id(n.value) for n in ast.walk(tree) if isinstance(n, ast.Expr)}
        hits += [
            f"{f.relative_to(LFD)}:{n.lineno}: {n.value[:60]!r}"
            for n in ast.walk(tree)
            if isinstance(n, ast.Constant) and isinstance(n.value, str) and id(n) not in docs
            if re.search("box", n.value, re.I)
        ]
    assert not hits, "box names in the analysis' keys or wording:\n" + "\n".join(hits)
    assert all(
        re.search("box|receptacle", old) and not re.search("box|receptacle", new) for old, new in RENAMED.items()
    )
    # and the report's paragraphs name the task's parts
    old = upgrade(json.loads(OLD.read_text()))["analysis"]
    extra = {"seating_bias": {**old["seating_bias"], "t_seat_s": 1.0, "n_demos": 4}}
    out = {
        "successes": 1,
        "n_trials": 2,
        "success_vs_displacement": {"mode": "random"},
        "attribution": {"components": {}},
        "final_position": {"final_x_mm": {"all": None, "seated": None}},
    }
    md = "\n".join(outcomes_md(out, extra, ("peg", "hole block")))
    assert "peg bias (peg in the reference's grasp - hole block centre)" in md and "Final peg position" in md
    assert "box" not in md and "receptacle" not in md
