"""Replay benchmarks: real-time factor of one closed-loop trial, and the 30-trial replay.

    .venv/bin/python -m benchmarks.run -k sim
    .venv/bin/python benchmarks/bench_sim.py        # prints the entries

Targets: >= 20x real time per trial with control and logging; 30 trials < 60 s.
The trial: the scripted box-in-box path (lfd.testing.replay.scripted_task, 20.8 s simulated at 1 kHz)
with the joint-impedance controller, the torque-limit filter, payload compensation, F/T and box
logging at 100 Hz. Peer: bare ``mj_step`` on the same model from the same start, replaying the
trial's commanded torques open loop (a minimal Python loop: set ctrl, step).
"""
from __future__ import annotations

import os
import time

import numpy as np


def _plan(n_trials: int = 1, **replay):
    from lfd.kinematics.robot import RobotConfig
    from lfd.sim.config import ReplayConfig
    from lfd.sim.trial import ReplayPlan
    from lfd.testing.replay import scripted_task
    from lfd.world.scene import T_W_R
    from lfd.world.task import TaskConfig

    task, robot = TaskConfig(), RobotConfig()
    pl, _ = scripted_task(task, robot)
    rcfg = ReplayConfig(n_trials=n_trials, **replay)
    return ReplayPlan(task=task, robot=robot, replay=rcfg, controller={"name": "joint_impedance"}, plugin_dirs=[],
                      T_W_S_true=T_W_R(task) @ pl.T_R_S, dq_true=np.zeros(7), dq_est=np.zeros(7),
                      t=pl.t, q_hat=pl.q, qd_hat=pl.qd, d=pl.d)


def bench_replay_trial_realtime() -> list[dict]:
    import mujoco

    from lfd.sim import pool as R

    plan = _plan(log_rate_hz=1000.0)
    R.init_worker(plan)
    W = R._WORKER
    m, d, idx = W["m"], W["d"], W["idx"]
    R._run_one((0, np.zeros(3)))  # warm-up, and the 1 kHz torque log for the peer
    r_full = R._run_one((0, np.zeros(3)))
    plan100 = _plan(log_rate_hz=100.0)
    R.init_worker(plan100)
    m, d, idx = R._WORKER["m"], R._WORKER["d"], R._WORKER["idx"]
    ours = []
    for _ in range(3):
        r = R._run_one((0, np.zeros(3)))
        ours.append(r.sim_s / r.wall_s)
    # peer: same model, same start, the logged torques replayed open loop with bare mj_step
    tau, grip = r_full.tau, R._WORKER["grip"]
    peer = []
    for _ in range(3):
        mujoco.mj_resetData(m, d)  # box at its start pose
        d.qpos[idx.qpos] = R._WORKER["ref"].q_t[0]
        d.qpos[idx.finger_qpos] = grip[0]
        mujoco.mj_forward(m, d)
        n = len(tau)
        t0 = time.perf_counter()
        for k in range(n):
            d.ctrl[idx.motors] = tau[k]
            d.ctrl[idx.gripper_act] = grip[k]
            mujoco.mj_step(m, d)
        peer.append(n * m.opt.timestep / (time.perf_counter() - t0))
    return [{
        "name": "replay: one closed-loop trial (1 kHz joint impedance + torque filter + logging), real-time factor",
        "ours": round(float(np.median(ours)), 2), "peer": round(float(np.median(peer)), 2),
        "peer_name": "bare mj_step on the same model (logged torques, open loop)", "unit": "x real time",
        "higher_is_better": True,
        "notes": f"{r.sim_s:.1f} s simulated, 1 ms step, implicitfast/elliptic; seated: {r.success}; target >= 20x; "
                 f"median of 3 (ours {np.round(ours, 1).tolist()}, peer {np.round(peer, 1).tolist()}); shared CPU",
    }]


def bench_replay_30_trials() -> list[dict]:
    from lfd.sim.displacement import sample_displacements
    from lfd.sim.pool import run_trials

    plan = _plan(n_trials=30)
    disp = sample_displacements(plan.replay.displacement, 30, np.random.default_rng(0))
    t0 = time.perf_counter()
    res = run_trials(plan, disp)
    wall = time.perf_counter() - t0
    k = sum(r.success for r in res)
    rtf = [r.sim_s / r.wall_s for r in res]
    workers = min(30, os.cpu_count() or 1)
    sim_total = sum(r.sim_s for r in res)
    return [{
        "name": "replay: 30 displaced trials in parallel (process pool), wall time",
        "ours": round(wall, 2), "peer": round(sim_total, 1), "peer_name": "real time of the 30 trials",
        "unit": "s", "higher_is_better": False,
        "notes": f"{workers} worker processes (spawn, incl. start-up); per-trial real-time factor "
                 f"{np.min(rtf):.1f}-{np.max(rtf):.1f}x; {k}/30 seated at the default displacement "
                 f"(no calibration errors); target < 60 s",
    }]


if __name__ == "__main__":
    for fn in (bench_replay_trial_realtime, bench_replay_30_trials):
        for e in fn():
            print(e)
