"""Calibration methods over many simulated robots, paired trial by trial, from a finished run's placement.

    python -m lfd.studies.robots_study RUN_DIR [N_ROBOTS=10] [N_TRIALS=12] [SIGMA_DEG]
                                        [--methods joint_offsets none] [--out study.json]

Robot draws ``robot_error.seed = 0 .. N_ROBOTS-1`` (the run's ``robot_error`` section otherwise,
SIGMA_DEG overriding its joint-offset sigma) are each calibrated by every method and replay the
same N_TRIALS displaced trials: the displacements (``displacement_seed``), the robot's errors and
each trial's noise draws are the same in every arm, so a trial is a pair of outcomes. Reported per
method: successes with a Wilson 95% interval, the mean tool errors at the grasp and the release,
the in-hand and the seat errors (``lfd.sim.accuracy``); per pair of methods: the 2x2 table and the
exact McNemar test on the discordant trials (``lfd.analysis.proportions``), and the mean paired
error difference with a t interval over robots (trials of one robot share its errors, so the robot
is the unit there).
Prints one line per robot while it runs, then one JSON object.
"""

from __future__ import annotations

import argparse
import json
import sys
from itertools import combinations
from pathlib import Path
from types import SimpleNamespace

import numpy as np
from pydantic import ValidationError

from lfd import registry
from lfd.analysis.proportions import paired_outcomes, wilson_interval
from lfd.artefacts import ArtefactStore
from lfd.config import format_validation_error
from lfd.errors import LfdError
from lfd.kinematics.robot import RobotModel, robot_config
from lfd.sim.accuracy import ERRORS, release_errors
from lfd.sim.config import ReplayConfig
from lfd.sim.displacement import sample_displacements
from lfd.sim.pool import run_trials
from lfd.sim.true_arm import TrueArm, draw_sim_robot
from lfd.stages.replay_plan import prepare_plan
from lfd.studies.aggregate_common import t_interval
from lfd.summary_keys import CONFIG_RENAMED, upgrade
from lfd.world.ft_sensor import FTSensorConfig
from lfd.world.robot_error import RobotError
from lfd.world.task import task_config


def _nested(items: list[str]) -> dict:
    """['a.b=1', 'c=x'] -> {'a': {'b': '1'}, 'c': 'x'} (values as strings; pydantic converts them)."""
    out: dict = {}
    for item in items:
        key, sep, value = item.partition("=")
        if not sep or not key:
            raise LfdError(f"--replay {item!r}: expected KEY=VALUE, e.g. held_nominal=grasp")
        d = out
        *head, last = key.split(".")
        for k in head:
            d = d.setdefault(k, {})
        d[last] = value
    return out


def _merge(a: dict, b: dict) -> dict:
    return {**a, **{k: _merge(a.get(k) or {}, v) if isinstance(v, dict) else v for k, v in b.items()}}


def study(
    run_dir,
    seeds,
    n_trials: int = 12,
    sigma_deg: float | None = None,
    methods=("joint_offsets", "none"),
    controller: str = "joint_impedance",
    workers: int = 1,
    displacement_seed: int = 0,
    log=print,
    replay: dict | None = None,
    on_robot=None,
) -> dict:
    """{seed: {method: {"success": [bool]*n, "tool_mm": [...], "in_hand_mm": [...], "seat_mm": [...]}}}.

    Robot ``seed`` is ``robot_error`` of the run with that seed (and ``sigma_deg`` if given); the
    calibration of robot ``seed`` draws its mocap session from ``default_rng(seed)`` in every method.
    ``replay``: overrides of the run's ``replay`` section (nested dict); ``on_robot(out)`` is called after
    each robot with the results so far."""
    store = ArtefactStore(run_dir)
    pl = store.load("placement")["placement"]
    cfg_json = (store.manifest("replay") or store.manifest("calibration") or {}).get("config") or {}
    cfg_json = upgrade(cfg_json, CONFIG_RENAMED)  # a run made before a config key was renamed: today's keys
    task = task_config(cfg_json.get("task") or {})
    robot = robot_config(cfg_json.get("robot") or {})
    try:
        rcfg = ReplayConfig(
            **_merge(cfg_json.get("replay") or {}, {**(replay or {}), "n_trials": n_trials, "workers": workers})
        )
    except ValidationError as e:
        raise LfdError(format_validation_error(e, prefix="replay", model=ReplayConfig)) from None
    if rcfg.perception != "blind" or rcfg.situations.enabled or rcfg.displacement.distribution == "demonstrated":
        raise LfdError(
            f"--replay: replay.perception={rcfg.perception}, situations.enabled={rcfg.situations.enabled}, "
            f"displacement.distribution={rcfg.displacement.distribution}: expected the plain blind replay "
            "with its own displacement scale (this study replays the run's one plan; run the replay stage "
            "for the others)"
        )
    robot_error = RobotError(**(cfg_json.get("robot_error") or {}))
    cfg = SimpleNamespace(
        task=task,
        robot=robot,
        replay=rcfg,
        robot_error=robot_error,
        ft_sensor=FTSensorConfig(**(cfg_json.get("ft_sensor") or {})),
        controller=registry.validate_section("controller", {"name": controller}),
        adaptation=registry.validate_section("adaptation", {"name": "none"}),
        plugin_dirs=[],
    )
    model = RobotModel(robot)
    disp = sample_displacements(rcfg.displacement, n_trials, np.random.default_rng(displacement_seed))
    out: dict = {}
    for seed in seeds:
        over = {"seed": int(seed)} | ({} if sigma_deg is None else {"joint_offset_sigma_deg": sigma_deg})
        truth = draw_sim_robot(RobotError(**{**robot_error.model_dump(), **over}), pl.T_R_S, robot)
        arm = TrueArm(truth, robot, task)
        row = {}
        for method in methods:
            cal, _ = registry.build("calibration", {"name": method})(
                model, pl.q, pl.T_R_S, arm, np.random.default_rng(int(seed))
            )
            plan, _ = prepare_plan(cfg, pl, cal, seed=int(seed), truth=truth)
            res = run_trials(plan, disp)
            acc = release_errors(plan, pl, res, arm)
            row[method] = {
                "success": [bool(r.success) for r in res],
                "displacement": [np.asarray(r.displacement, float).tolist() for r in res],
                **{k: [a[k] for a in acc.get("trials", [])] for k in ERRORS},
            }
        out[int(seed)] = row
        log(seed, {m: sum(v["success"]) for m, v in row.items()}, flush=True)
        if on_robot is not None:
            on_robot(out)
    return out


def result(per_robot: dict, methods) -> dict:
    """The printed JSON object: per robot, the summary, and the short form (successes per robot)."""
    out = {"per_robot": per_robot, **summarise(per_robot, tuple(methods))}
    out["successes"] = {s: {m: int(sum(v["success"])) for m, v in row.items()} for s, row in per_robot.items()}
    out["total"] = {m: r["successes"] for m, r in out["methods"].items()}
    return out


def summarise(per_robot: dict, methods) -> dict:
    """Totals per method and the paired comparison of every pair of methods (see the module doc)."""
    seeds = list(per_robot)
    flat = {
        m: {k: np.concatenate([np.asarray(per_robot[s][m][k], float) for s in seeds]) for k in ("success", *ERRORS)}
        for m in methods
    }
    res: dict = {"robots": len(seeds), "trials_per_method": int(len(flat[methods[0]]["success"])), "methods": {}}
    for m in methods:
        ok = flat[m]["success"].astype(bool)
        k, n = int(ok.sum()), len(ok)
        res["methods"][m] = {
            "successes": k,
            "n": n,
            "rate": k / n,
            "ci95": list(wilson_interval(k, n)),
            **{f"{e}_mean": float(np.mean(flat[m][e])) for e in ERRORS if len(flat[m][e])},
            # a dropped box is 250 mm off: the median says what a typical trial did
            **{f"{e}_median": float(np.median(flat[m][e])) for e in ERRORS if len(flat[m][e])},
        }
    res["paired"] = []
    for a, b in combinations(methods, 2):
        p = paired_outcomes(flat[a]["success"].astype(bool), flat[b]["success"].astype(bool))
        p.update(a_method=a, b_method=b)
        for e in ERRORS:
            per_seed = [np.mean(per_robot[s][a][e]) - np.mean(per_robot[s][b][e]) for s in seeds if per_robot[s][a][e]]
            if per_seed:
                mean, lo, hi = t_interval(per_seed)
                p[f"{e}_difference"] = {"mean": mean, "ci95": [lo, hi], "n_robots": len(per_seed)}
        res["paired"].append(p)
    return res


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m lfd.studies.robots_study", description=__doc__.splitlines()[0])
    ap.add_argument("run_dir", type=Path, help="a run folder with a finished placement stage")
    ap.add_argument("n_robots", type=int, nargs="?", default=10, help="robot draws (seeds 0 .. n-1)")
    ap.add_argument("n_trials", type=int, nargs="?", default=12, help="displaced trials per robot and method")
    ap.add_argument(
        "sigma_deg",
        type=float,
        nargs="?",
        default=None,
        help="joint offset sigma of each draw, deg (default: the run's robot_error)",
    )
    ap.add_argument("--methods", nargs="+", default=["joint_offsets", "none"], help="calibration methods compared")
    ap.add_argument("--out", type=Path, default=None, help="also write the JSON result to this file")
    ap.add_argument(
        "--replay",
        nargs="+",
        default=[],
        metavar="KEY=VALUE",
        help="override the run's replay section, e.g. held_nominal=grasp displacement.scale=0.5",
    )
    a = ap.parse_args(argv)
    if not a.run_dir.is_dir():
        print(f"robots_study: {a.run_dir}: not a folder", file=sys.stderr)
        return 2
    if a.n_robots < 1 or a.n_trials < 1:
        print(f"robots_study: n_robots={a.n_robots}, n_trials={a.n_trials}; expected at least 1 each", file=sys.stderr)
        return 2
    if a.sigma_deg is not None and a.sigma_deg < 0:
        print(f"robots_study: sigma_deg={a.sigma_deg}; expected >= 0", file=sys.stderr)
        return 2
    registry.discover([])
    unknown = [m for m in a.methods if m not in registry.options("calibration")]
    if unknown or len(set(a.methods)) < 2:
        print(
            f"robots_study: --methods {' '.join(a.methods)}: expected two or more distinct calibration methods of "
            f"{sorted(registry.options('calibration'))}",
            file=sys.stderr,
        )
        return 2

    def save(per_robot):  # after every robot, so that a long study leaves what it has
        if a.out is not None:
            a.out.write_text(json.dumps(result(per_robot, a.methods)) + "\n")

    try:
        per_robot = study(
            a.run_dir,
            range(a.n_robots),
            a.n_trials,
            a.sigma_deg,
            tuple(a.methods),
            replay=_nested(a.replay),
            on_robot=save,
        )
    except (LfdError, FileNotFoundError) as e:
        print(f"robots_study: {e}", file=sys.stderr)
        return 2
    print(json.dumps(result(per_robot, a.methods)))
    return 0


if __name__ == "__main__":
    sys.exit(main())
