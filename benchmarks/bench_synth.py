"""Synthetic-world benchmarks: generating the default demonstrations, and the physics stepping.

    .venv/bin/python -m benchmarks.run -k synth
    .venv/bin/python benchmarks/bench_synth.py        # prints the entries

Target: the default 4 trials of 25 s generated in under a minute on the 2-core machine.
"""

from __future__ import annotations

import tempfile
import time
from pathlib import Path

import numpy as np


def _parts():
    from lfd.synth.params import SyntheticParams
    from lfd.world.markers import resolve_layout
    from lfd.world.task import TaskConfig

    return TaskConfig(), resolve_layout(None), SyntheticParams()


def bench_generate_default() -> list[dict]:
    """Default config (4 trials x 25 s): simulate at 1 kHz, record (markers 120 Hz, F/T 960 Hz),
    write C3D + truth npz. Peer: the trials' real duration (100 s of demonstration)."""
    from lfd.synth.demos import generate

    task, layout, params = _parts()
    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        man = generate(params, task, layout, seed=0, folder=Path(tmp))
        seconds = time.perf_counter() - t0
    demo_s = params.n_trials * params.duration
    return [
        {
            "name": "synthetic demos: default 4 trials x 25 s (sim + record + C3D)",
            "ours": round(seconds, 3),
            "peer": demo_s,
            "peer_name": "real time of the demonstrations",
            "unit": "s",
            "higher_is_better": False,
            "notes": f"{demo_s / seconds:.0f}x faster than real time; all "
            f"inserted: {all(man['inserted'])}; target < 60 s",
        }
    ]


def bench_physics_stepping() -> list[dict]:
    """Stepping one 25 s trial (25 000 steps with contacts): mujoco.rollout (ours, native loop) vs a
    Python loop of mj_step setting ctrl each step (the plain way), same model, controls and start."""
    import mujoco
    from mujoco import rollout

    from lfd.synth.simulate import SynthWorld

    task, layout, params = _parts()
    world = SynthWorld(task, layout, params)
    sim = world.simulate(np.random.default_rng(0))  # gives a realistic control sequence
    m = world.model
    ctrl = np.zeros((len(sim.t), m.nu))
    ctrl[:, world._act_hand] = sim.q_target
    ctrl[:, world._act_grip] = sim.grip
    d = mujoco.MjData(m)
    mujoco.mj_resetData(m, d)
    d.qpos[world._qadr_hand] = sim.q_target[0]
    adr = world._qadr_box
    d.qpos[adr : adr + 3] = sim.T_W_B[0, :3, 3]
    from lfd.geometry import matrix_to_quat

    d.qpos[adr + 3 : adr + 7] = matrix_to_quat(sim.T_W_B[0, :3, :3], order="wxyz")
    mujoco.mj_forward(m, d)
    spec = mujoco.mjtState.mjSTATE_FULLPHYSICS
    s0 = np.empty(mujoco.mj_stateSize(m, spec))
    mujoco.mj_getState(m, d, s0, spec)

    t0 = time.perf_counter()
    _, sens = rollout.rollout(m, d, s0[None], ctrl[None])
    t_roll = time.perf_counter() - t0

    mujoco.mj_setState(m, d, s0, spec)
    out = np.empty((len(ctrl), m.nsensordata))
    t0 = time.perf_counter()
    for i in range(len(ctrl)):
        d.ctrl[:] = ctrl[i]
        mujoco.mj_step(m, d)
        out[i] = d.sensordata
    t_loop = time.perf_counter() - t0
    n = len(ctrl)
    same = bool(np.allclose(out[:, 13:16], sens[0, :, 13:16], atol=1e-6))
    return [
        {
            "name": "physics: one 25 s trial stepped at 1 kHz",
            "ours": round(n / t_roll),
            "peer": round(n / t_loop),
            "peer_name": "Python mj_step loop",
            "unit": "steps/s",
            "higher_is_better": True,
            "notes": f"mujoco.rollout vs per-step Python; same box trajectory: {same}",
        }
    ]


if __name__ == "__main__":
    for f in (bench_generate_default, bench_physics_stepping):
        for e in f():
            print(e)
