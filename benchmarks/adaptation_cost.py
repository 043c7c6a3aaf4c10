"""What an online adaptation policy costs a replay trial, beside ``adaptation=none`` in the same process.

    python -m benchmarks.adaptation_cost RUN_DIR [--trials 0,4,6,7] [--policies rim_recovery,wrench_servo,search]

RUN_DIR is a finished default run (its placement, calibration and reference are reused; trial i is that
run's trial i: its displacement and its draws). Each policy and ``none`` gets one replay worker (the
model, the controller, the policy's context: what a run builds once per worker, timed apart as
``setup``); then each trial runs once per policy and ``none``, in turn, ``--repeats`` times, and the CPU
time of each is the median over the repeats. Prints the ratio to ``none`` per trial (a policy's trial
simulates the room its held clock used on top) and per simulated second, medians over the trials. Not
part of ``make bench``: it needs a finished run.
"""

from __future__ import annotations

import argparse
import sys
import time

import numpy as np

from lfd import api
from lfd.errors import LfdError
from lfd.sim import pool
from lfd.sim.true_arm import draw_sim_robot
from lfd.stages.replay_plan import prepare_plan


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m benchmarks.adaptation_cost", description=__doc__.split("\n")[0])
    ap.add_argument("run_dir")
    ap.add_argument("--trials", default="0,4,6,7")
    ap.add_argument("--policies", default="rim_recovery,wrench_servo,search")
    ap.add_argument("--repeats", type=int, default=2)
    a = ap.parse_args(argv)
    try:
        run = api.load_run(a.run_dir)
        pl, cal = run.artefacts["placement"]["placement"], run.artefacts["calibration"]["calibration"]
        ref = run.artefacts["regressor"]["reference"]
        rows = run.summary["replay"]["trials"]
    except KeyError as e:
        print(f"{a.run_dir}: not a finished run (no {e})", file=sys.stderr)
        return 2
    except LfdError as e:
        print(e, file=sys.stderr)
        return 2
    trials = [int(x) for x in a.trials.split(",")]
    if any(not 0 <= i < len(rows) for i in trials):
        print(f"--trials {a.trials}: the run has trials 0..{len(rows) - 1}", file=sys.stderr)
        return 2
    disp = np.array(
        [
            [
                r["displacement"]["dx_mm"] / 1e3,
                r["displacement"]["dy_mm"] / 1e3,
                np.deg2rad(r["displacement"]["dyaw_deg"]),
            ]
            for r in rows
        ]
    )
    policies = ["none"] + [p for p in a.policies.split(",") if p and p != "none"]
    workers, setup = {}, {}
    for pol in policies:
        cfg = api.compose([f"adaptation={pol}", "replay.workers=1"])
        plan, _ = prepare_plan(
            cfg, pl, cal, seed=0, truth=draw_sim_robot(cfg.robot_error, pl.T_R_S, cfg.robot), reference=ref
        )
        t0 = time.process_time()
        pool.init_worker(plan)
        setup[pol] = time.process_time() - t0
        workers[pol] = dict(pool._WORKER)
    cpu = {p: {i: [] for i in trials} for p in policies}
    sim = {p: {} for p in policies}
    for _ in range(a.repeats):
        for pol in policies:
            for i in trials:
                t0 = time.process_time()
                r = pool.run_trial(i, disp[i], **workers[pol])
                cpu[pol][i].append(time.process_time() - t0)
                sim[pol][i] = r.sim_s
    base = np.array([np.median(cpu["none"][i]) for i in trials])
    base_sim = np.array([sim["none"][i] for i in trials])
    for pol in policies:
        c = np.array([np.median(cpu[pol][i]) for i in trials])
        s = np.array([sim[pol][i] for i in trials])
        print(
            f"{pol:14s} CPU s per trial {np.round(c, 2).tolist()} (simulated s {np.round(s, 2).tolist()}; setup "
            f"{setup[pol]:.2f} s)  ratio to none {np.median(c / base):.3f} per trial, "
            f"{np.median((c / s) / (base / base_sim)):.3f} per simulated second"
        )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
