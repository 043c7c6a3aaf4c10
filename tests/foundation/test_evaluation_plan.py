"""lfd-eval's protocol without running jobs: the seeds each split gives, the refusals, the shipped table."""

import subprocess
import sys

import pytest

from lfd.errors import ConfigError
from lfd.studies import evaluation_plan as ev
from tests.conftest import ROOT


def _table(**kw):
    return ev.Table.model_validate(
        {
            "rows": [
                {"name": "a", "overrides": ["adaptation=none"]},
                {"name": "b", "overrides": ["calibration=none"], "demo_sets": 1},
            ],
            "comparisons": [["a", "b"]],
            **kw,
        }
    )


def _seeds(job):
    return dict(o.split("=", 1) for o in job.overrides if "=" in o and not o.startswith("+"))


@pytest.mark.parametrize("split,robot0,demo0,offset", [("development", 0, 0, 0), ("evaluation", 1000, 1000, 10000)])
def test_each_split_draws_its_own_seeds(split, robot0, demo0, offset):
    t = _table(robots=10, demo_sets=3, trials=30)
    jobs = ev.plan_jobs(t, split, "full", 10, 3, 30, [], jobs=1)
    assert len(jobs) == 10 * 3 + 10 * 1  # row b asked for one demonstration set
    for j in jobs:
        s = _seeds(j)
        assert int(s["robot_error.seed"]) == j.robot_seed
        assert int(s["replay.displacement.seed"]) == offset + j.robot_seed
        assert int(s["demos.seed"]) == int(s["seed"]) == j.demo_seed and s["replay.n_trials"] == "30"
        lo, hi = ev.SPLITS[split].robots
        assert lo <= j.robot_seed <= hi
    assert {j.robot_seed for j in jobs} == set(range(robot0, robot0 + 10))
    assert {j.demo_seed for j in jobs if j.row == "a"} == {demo0, demo0 + 1, demo0 + 2}
    assert {j.demo_seed for j in jobs if j.row == "b"} == {demo0}
    # the protocol's seeds come after the row's overrides, so a row cannot set its own draws
    o = list(jobs[0].overrides)
    assert o.index("adaptation=none") < o.index(f"robot_error.seed={robot0}")


def test_development_and_evaluation_draws_never_meet():
    d, e = ev.SPLITS["development"], ev.SPLITS["evaluation"]
    assert d.robots[1] < e.robots[0] and d.demos[1] < e.demos[0]
    dev_disp = {d.displacement_offset + r for r in range(d.robots[0], d.robots[1] + 1)}
    eval_disp = {e.displacement_offset + r for r in range(e.robots[0], e.robots[1] + 1)}
    assert not dev_disp & eval_disp


def test_evaluation_split_refusals():
    t = _table(robots=10, demo_sets=3, trials=30)
    ev.check_split(t, "evaluation", 10, 3, 30, "full", True)  # as registered: fine
    with pytest.raises(ConfigError, match="as registered"):
        ev.check_split(t, "evaluation", 2, 3, 30, "full", True)
    with pytest.raises(ConfigError, match=">= 10 robots"):
        ev.check_split(_table(robots=5), "evaluation", 5, 3, 30, "full", True)
    thin = ev.Table.model_validate({"rows": [{"name": "a", "demo_sets": 2}], "robots": 10})
    with pytest.raises(ConfigError, match="row a has 2 demonstration sets"):
        ev.check_split(thin, "evaluation", 10, 3, 30, "full", True)
    with pytest.raises(ConfigError, match="pass --split evaluation"):
        ev.check_split(_table(split="evaluation"), "development", 10, 3, 30, "full", False)
    ev.check_split(_table(split="evaluation"), "development", 10, 3, 30, "full", True)  # asked for by name
    ev.check_split(t, "evaluation", 10, 3, 30, "full", True, ["cache_dir=/tmp/c"])
    with pytest.raises(ConfigError, match="would change the registered rows"):
        ev.check_split(t, "evaluation", 10, 3, 30, "full", True, ["adaptation=wrench_servo"])
    with pytest.raises(ConfigError, match="sets replay.displacement.seed"):
        ev.check_split(t, "development", 10, 3, 30, "full", False, ["replay.displacement.seed=3"])
    with pytest.raises(ValueError, match="sets robot_error.seed"):
        ev.Table.model_validate({"rows": [{"name": "a", "overrides": ["+robot_error.seed=3"]}]})


def test_the_shipped_table_is_a_valid_evaluation_table():
    t, path = ev.load_table("default")
    assert path.name == "default.yaml" and t.robots >= 10 and t.trials >= 30
    ev.check_split(t, "evaluation", t.robots, t.demo_sets, t.trials, "full", True)
    names = [r.name for r in t.rows]
    assert ["none", "calibration_none"] in [list(c) for c in t.comparisons] and "none_randomised" in names


def _cli(*args):
    return subprocess.run(
        [sys.executable, "-m", "lfd.studies.evaluation", *args],
        check=False,
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=120,
    )


def test_cli_refuses_a_foreign_out_and_an_unflagged_evaluation(tmp_path):
    (tmp_path / "mine.txt").write_text("not lfd's")
    r = _cli("--size", "smoke", "--out", str(tmp_path))
    assert r.returncode == 2 and r.stderr.count("\n") == 1 and "did not write" in r.stderr
    assert sorted(p.name for p in tmp_path.iterdir()) == ["mine.txt"]
    r = _cli("--split", "evaluation", "--robots", "2", "--out", str(tmp_path / "e"))
    assert r.returncode == 2 and "as registered" in r.stderr and not (tmp_path / "e").exists()


def test_every_shipped_table_runs_as_registered_and_its_rows_compose():
    """Each conf/evaluation/*.yaml passes the evaluation split's checks, and one job of each row composes and
    validates with the protocol's seeds (a row naming a robot, a controller or a key that does not exist
    would fail here, not hours into a run)."""
    import lfd
    from lfd.composition import CONF_DIR

    names = sorted(p.stem for p in (CONF_DIR / "evaluation").glob("*.yaml"))
    assert {"calibration", "default", "headline", "impedance", "robots", "step_invariance", "tasks"} <= set(names)
    for name in names:
        t, _ = ev.load_table(name)
        ev.check_split(t, "evaluation", t.robots, t.demo_sets, t.trials, "full", True)
        jobs = ev.plan_jobs(t, "evaluation", "full", t.robots, t.demo_sets, t.trials, [], 1)
        assert len(jobs) == sum(r.demo_sets or t.demo_sets for r in t.rows) * t.robots
        for row in t.rows:
            job = next(j for j in jobs if j.row == row.name)
            cfg = lfd.compose(list(job.overrides))
            assert cfg.robot_error.seed == job.robot_seed >= 1000 and cfg.replay.n_trials == t.trials


def test_progress_lines_say_how_long_is_left_at_the_pace_so_far():
    from lfd.studies.evaluation_runs import progress_line

    assert progress_line("robot", 4, 22, 940.0) == "[lfd-eval] robot 4/22 (940 s, ~4230 s left)"
    assert progress_line("robot", 22, 22, 5000.0) == "[lfd-eval] robot 22/22 (5000 s)"  # nothing left to say
    assert progress_line("upstream", 1, 3, 39.0, "InputError: x").endswith("(39 s, ~78 s left) failed: InputError: x")


def test_the_tasks_table_composes_both_tasks_under_the_best_policy():
    """conf/evaluation/tasks.yaml (docs/tasks.md): valid for the evaluation split as registered, and each row's
    smoke-size job composes into its task with the wrench servo, the perceived start and the issue's displacement."""
    import lfd

    t, path = ev.load_table("tasks")
    ev.check_split(t, "evaluation", t.robots, t.demo_sets, t.trials, "full", True)
    assert len(ev.plan_jobs(t, "evaluation", "full", t.robots, t.demo_sets, t.trials, [], 1)) == 2 * 10 * 3
    jobs = ev.plan_jobs(t, "development", "smoke", 1, 1, 2, [], 1)
    assert [j.row for j in jobs] == ["box_in_box", "peg_in_hole"]
    for j in jobs:
        cfg = lfd.compose(list(j.overrides))
        assert cfg.task.name == j.row and cfg.adaptation.name == "wrench_servo" and cfg.adaptation.gain_twist == 0
        assert cfg.replay.perception == "mocap" and cfg.replay.n_trials == 2 and cfg.robot_error.seed == 0
        assert (cfg.replay.displacement.pos_mm, cfg.replay.displacement.yaw_deg) == (1.0, 2.0)
        assert cfg.task.release.mode == ("felt" if j.row == "peg_in_hole" else "planned")  # each task's own release
