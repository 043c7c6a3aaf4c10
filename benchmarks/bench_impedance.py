"""CPU per simulated second of ``controller=variable_impedance`` beside ``joint_impedance``.

    .venv/bin/python -m benchmarks.run -k impedance
    .venv/bin/python benchmarks/bench_impedance.py        # prints the entry

The trial of ``bench_sim`` (the scripted box-in-box path, the default drawn robot, the controller with its
own model, 100 Hz logging), once per controller, alternating, 5 times each; the cost is the control loop's
process CPU time (``TrialResult.cpu_s``: on a shared machine the wall time also counts the other processes)
per simulated second, the controller's per-trial set-up (its schedules: ``reset``) in the notes.
variable_impedance runs with the feedforward on a demonstrated press of 3 N over the last
third of the path and a covariance that is loose in the middle third (so its schedule, tank and
feedforward all act). Target: <= 1.1x joint impedance's CPU per simulated second.
"""

from __future__ import annotations

import numpy as np

try:
    from benchmarks.bench_sim import _plan
except ImportError:  # run as a script
    from bench_sim import _plan


def _demo(plan) -> None:
    """The demonstrations' statistics a replay stage would hand over, on the plan's own path."""
    from lfd.kinematics.robot import RobotModel
    from lfd.world.scene import T_W_R

    t = plan.t
    T_R_S = np.linalg.inv(T_W_R(plan.task)) @ plan.T_W_S_true
    T_R_E = T_R_S @ RobotModel(plan.robot).fk(plan.q_hat).detach().numpy()
    third = (t > t[0] + (t[-1] - t[0]) / 3) & (t < t[0] + 2 * (t[-1] - t[0]) / 3)
    sd = np.where(third, 10e-3, 0.5e-3)
    cov = np.eye(7)[None] * (sd**2)[:, None, None]
    w = np.zeros((len(t), 6))
    w[t > t[0] + 2 * (t[-1] - t[0]) / 3, 2] = -3.0
    plan.demo_pose = {"t": t, "R": T_R_E[:, :3, :3], "cov": cov}
    plan.demo_wrench = {"t": t, "mean": w}
    plan.T_R_S_est = T_R_S


def bench_variable_impedance_cpu() -> list[dict]:
    import time

    from lfd.composition import discover
    from lfd.sim import pool as R
    from lfd.sim.true_arm import draw_sim_robot
    from lfd.world.robot_error import RobotError
    from lfd.world.scene import T_W_R

    discover([])  # variable_impedance is a built-in the plan's controller section is checked against
    plans = {}
    for name in ("joint_impedance", "variable_impedance"):
        p = _plan(log_rate_hz=100.0)
        p.truth = draw_sim_robot(RobotError(), np.linalg.inv(T_W_R(p.task)) @ p.T_W_S_true)
        p.controller = {"name": name} if name == "joint_impedance" else {"name": name, "feedforward": True}
        _demo(p)
        plans[name] = p
    cpu = {k: [] for k in plans}
    wall = {k: [] for k in plans}
    info = {}
    for _ in range(5):
        for name, p in plans.items():
            R.init_worker(p)
            r = R._run_one((0, np.zeros(3)))
            cpu[name].append(r.cpu_s / r.sim_s)
            wall[name].append(r.wall_s / r.sim_s)
            info[name] = (r.success, r.interventions)
    ctrl, ref = R._WORKER["ctrl"], R._WORKER["ref"]  # the last worker is variable_impedance's
    setup = []
    for _ in range(3):
        c0 = time.process_time()
        ctrl.reset(ref)
        setup.append(time.process_time() - c0)
    ours, peer = float(np.median(cpu["variable_impedance"])), float(np.median(cpu["joint_impedance"]))
    w_ours, w_peer = float(np.median(wall["variable_impedance"])), float(np.median(wall["joint_impedance"]))
    return [
        {
            "name": "replay: variable_impedance (schedule + tank + feedforward, own-model Jacobian), "
            "CPU per simulated s",
            "ours": round(ours, 4),
            "peer": round(peer, 4),
            "peer_name": "joint_impedance, same trial",
            "unit": "s/s",
            "higher_is_better": False,
            "notes": f"ratio {ours / peer:.2f}x (target <= 1.1x); the control loop's process CPU, median of 5 "
            f"alternating runs (ours {np.round(cpu['variable_impedance'], 3).tolist()}, peer "
            f"{np.round(cpu['joint_impedance'], 3).tolist()}); wall per simulated s {w_ours:.3f} vs {w_peer:.3f} "
            f"({w_ours / w_peer:.2f}x); the schedules' set-up per trial (reset) {np.median(setup):.3f} s CPU; "
            f"seated / filter interventions: {info}; shared CPU",
        }
    ]


if __name__ == "__main__":
    for row in bench_variable_impedance_cpu():
        print(row)
