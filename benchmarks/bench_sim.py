"""Replay benchmarks: real-time factor of one closed-loop trial, and the 30-trial replay.

    .venv/bin/python -m benchmarks.run -k sim
    .venv/bin/python benchmarks/bench_sim.py        # prints the entries

Targets: >= 20x real time per trial with control and logging; 30 trials < 60 s; the native engine's
30 trials at >= 2x the aggregate real-time factor of a bare Python ``mj_step`` loop, same model and workers.
The trial: the scripted box-in-box path (lfd.testing.replay.scripted_task, 20.8 s simulated at 1 kHz)
with the joint-impedance controller, the torque-limit filter, payload compensation, F/T and box
logging at 100 Hz. Peer: bare ``mj_step`` on the same model from the same start, replaying the
trial's commanded torques open loop (a minimal Python loop: set ctrl, step).
"""

from __future__ import annotations

import multiprocessing as mp
import os
import time

import numpy as np

_BARE: dict = {}  # a bare-loop worker's model and controls (set by _bare_init)


def _plan(n_trials: int = 1, **replay):
    from lfd.kinematics.robot import robot_config
    from lfd.sim.config import ReplayConfig
    from lfd.testing.replay import scripted_plan, scripted_task
    from lfd.world.task import TaskConfig

    task, robot = TaskConfig(), robot_config()
    pl, _ = scripted_task(task, robot)
    return scripted_plan(pl, task, robot, ReplayConfig(n_trials=n_trials, **replay))


def bench_replay_trial_realtime() -> list[dict]:
    import mujoco

    from lfd.sim import pool as R
    from lfd.sim.true_arm import draw_sim_robot
    from lfd.world.robot_error import RobotError
    from lfd.world.scene import T_W_R

    plan = _plan(log_rate_hz=1000.0)
    # the default drawn robot: the controller with its own model, estimated velocity, lagging actuators
    truth = draw_sim_robot(RobotError(), np.linalg.inv(T_W_R(plan.task)) @ plan.T_W_S_true)
    plan.truth = truth
    R.init_worker(plan)
    W = R._WORKER
    m, d, idx = W["m"], W["d"], W["idx"]
    R._run_one((0, np.zeros(3)))  # warm-up, and the 1 kHz torque log for the peer
    r_full = R._run_one((0, np.zeros(3)))
    plan100 = _plan(log_rate_hz=100.0)
    plan100.truth = truth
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
            for _ in range(plan100.replay.physics_substeps):  # every physics step of the control period
                mujoco.mj_step(m, d)
        peer.append(n * plan100.replay.timestep / (time.perf_counter() - t0))
    return [
        {
            "name": "replay: one closed-loop trial (1 kHz joint impedance + torque filter + logging), real-time factor",
            # since 2026-12-25 the controller's own model is in the loop (the earlier row: 0.52x the bare loop)
            "ours": round(float(np.median(ours)), 2),
            "peer": round(float(np.median(peer)), 2),
            "peer_name": "bare mj_step on the same model (logged torques, open loop)",
            "unit": "x real time",
            "higher_is_better": True,
            "notes": f"{r.sim_s:.1f} s simulated, 1 ms control period, "
            f"{plan100.replay.timestep / plan100.replay.physics_substeps * 1e3:g} "
            f"ms physics step, implicitfast/elliptic; seated: {r.success}; target >= 20x; "
            f"median of 3 (ours {np.round(ours, 1).tolist()}, peer {np.round(peer, 1).tolist()}); shared CPU",
        }
    ]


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
    return [
        {
            "name": "replay: 30 displaced trials in parallel (process pool), wall time",
            "ours": round(wall, 2),
            "peer": round(sim_total, 1),
            "peer_name": "real time of the 30 trials",
            "unit": "s",
            "higher_is_better": False,
            "notes": f"{workers} worker processes (spawn, incl. start-up); per-trial real-time factor "
            f"{np.min(rtf):.1f}-{np.max(rtf):.1f}x; {k}/30 seated at the default displacement "
            f"(no calibration errors); target < 60 s",
        }
    ]


def _bare_init(plan, tau, grip) -> None:
    import mujoco

    from lfd.sim.robot import RobotIndex
    from lfd.sim.trial_setup import build_model, control_reference

    m = build_model(plan)
    _, ref = control_reference(plan, False)
    _BARE.update(plan=plan, m=m, d=mujoco.MjData(m), idx=RobotIndex.of(m, plan.task), q0=ref.q_t[0], tau=tau, grip=grip)


def _bare_trial(disp) -> float:
    """One trial's length of bare mj_step from the trial's start (every physics step), the logged torques open
    loop; loop seconds."""
    import mujoco

    from lfd.sim.trial_setup import start_trial

    W = _BARE
    m, d, idx, tau, grip = W["m"], W["d"], W["idx"], W["tau"], W["grip"]
    start_trial(m, d, W["plan"], idx, np.asarray(disp, float), W["q0"], grip[0])
    ms, ga, ctrl, step = idx.motors, idx.gripper_act, d.ctrl, mujoco.mj_step
    sub = range(int(W["plan"].replay.physics_substeps))  # physics steps per control period
    t0 = time.perf_counter()
    for k in range(len(tau)):
        ctrl[ms] = tau[k]
        ctrl[ga] = grip[k]
        for _ in sub:
            step(m, d)
    return time.perf_counter() - t0


def _bare_trials(plan, disp, tau, grip, workers: int) -> None:
    """The bare loop over every trial, in a process pool built like the python engine's."""
    with mp.get_context("spawn").Pool(workers, initializer=_bare_init, initargs=(plan, tau, grip)) as pool:
        pool.map(_bare_trial, list(disp), chunksize=1)


def bench_replay_engines_30_trials(repeats: int = 3) -> list[dict]:
    """30 trials three ways, same model, same workers: bare mj_step loop, python engine, native engine.

    Each figure is the aggregate real-time factor (30 x simulated time / wall time of the call, worker
    start-up and model build included); the three are run back to back, ``repeats`` times, medians reported.
    """
    from dataclasses import replace

    from lfd.composition import discover
    from lfd.sim import pool as R
    from lfd.sim.displacement import sample_displacements
    from lfd.sim.pool import run_trials

    discover([])
    workers = min(30, os.cpu_count() or 1)
    plan = _plan(n_trials=30)
    disp = sample_displacements(plan.replay.displacement, 30, np.random.default_rng(0))
    # the bare loop's controls: the python engine's commanded torques of the undisplaced trial, every step
    R.init_worker(_plan(log_rate_hz=1000.0))
    tau, grip = R._run_one((0, np.zeros(3))).tau, R._WORKER["grip"]
    sim_total = 30 * len(tau) * plan.replay.timestep
    rtf = {"bare": [], "python": [], "native": []}
    res = {}
    for _ in range(repeats):
        t0 = time.perf_counter()
        _bare_trials(plan, disp, tau, grip, workers)
        rtf["bare"].append(sim_total / (time.perf_counter() - t0))
        for engine in ("python", "native"):
            p = replace(plan, replay=plan.replay.model_copy(update={"engine": engine}))
            t0 = time.perf_counter()
            res[engine] = run_trials(p, disp, workers=workers)
            rtf[engine].append(sim_total / (time.perf_counter() - t0))
    med = {k: float(np.median(v)) for k, v in rtf.items()}
    ratio_bare = float(np.median(np.array(rtf["native"]) / np.array(rtf["bare"])))
    ratio_py = float(np.median(np.array(rtf["native"]) / np.array(rtf["python"])))
    py, nat = res["python"], res["native"]
    same = sum(a.success == b.success for a, b in zip(py, nat))
    dq = max(float(np.abs(a.q - b.q).max()) for a, b in zip(py, nat))
    common = (
        f"{workers} workers (processes for bare and python, threads of one process for native; start-up "
        f"included); 30 x {len(tau) * plan.replay.timestep:.1f} s simulated; median of {repeats} back-to-back "
        f"rounds (bare {np.round(rtf['bare'], 1).tolist()}, python {np.round(rtf['python'], 1).tolist()}, "
        f"native {np.round(rtf['native'], 1).tolist()}); shared CPU"
    )
    return [
        {
            "name": "replay: 30 trials, native engine (actuators + "
            "mujoco.batch) vs bare Python mj_step loop, aggregate "
            "real-time factor",
            "ours": round(med["native"], 2),
            "peer": round(med["bare"], 2),
            "peer_name": "bare mj_step loop on the same model (logged torques, open loop), same workers",
            "unit": "x real time",
            "higher_is_better": True,
            "notes": f"target >= 2x; median ratio {ratio_bare:.2f}x; {common}",
        },
        {
            "name": "replay: 30 trials, native engine vs python engine (1 kHz Python loop), aggregate real-time factor",
            "ours": round(med["native"], 2),
            "peer": round(med["python"], 2),
            "peer_name": "replay.engine=python, same workers",
            "unit": "x real time",
            "higher_is_better": True,
            "notes": f"median ratio {ratio_py:.2f}x; python engine / bare "
            f"loop {med['python'] / med['bare']:.2f}x; seated "
            f"python {sum(r.success for r in py)}/30, native {sum(r.success for r in nat)}/30, same outcome "
            f"{same}/30; max |q_python - q_native| {dq * 1e3:.2f} mrad; {common}",
        },
    ]


if __name__ == "__main__":
    for fn in (bench_replay_trial_realtime, bench_replay_30_trials, bench_replay_engines_30_trials):
        for e in fn():
            print(e)
