"""Scaling curves, each beside its peer: placement vs bases and vs reference length, replay vs trials
and vs workers, GMR fit vs samples and vs K; the peak memory of every point.

    python -m benchmarks.run -k scaling            # the full sizes (minutes); writes docs/figures/bench_*.png
    python -m benchmarks.run -k scaling --quick    # tiny sizes (what the tests run)

Each function returns curve entries ``{"name", "slug", "curve": {...}}``; benchmarks.run renders a
table per curve in BENCHMARKS.md and plots it (time and peak memory against the swept size).
Peak memory of a point: the peak RSS above the process's RSS when the point started, worker
processes included (benchmarks.memory.PeakRSS).
"""

from __future__ import annotations

import os
import time
from dataclasses import replace

import numpy as np

from benchmarks.memory import PeakRSS


def quick() -> bool:
    return os.environ.get("LFD_BENCH_QUICK", "").strip() not in ("", "0")


def _timed(fn):
    """(seconds, peak MB above the start, fn's result)."""
    with PeakRSS() as m:
        t0 = time.perf_counter()
        out = fn()
        s = time.perf_counter() - t0
    return s, m.mb, out


def _curve(name, slug, x_name, x, unit, ours, peer, ours_name, peer_name, ours_mb, peer_mb, notes, log_x=True):
    return {
        "name": name,
        "slug": slug,
        "curve": {
            "x_name": x_name,
            "x": list(x),
            "unit": unit,
            "ours": ours,
            "peer": peer,
            "ours_name": ours_name,
            "peer_name": peer_name,
            "ours_mb": ours_mb,
            "peer_mb": peer_mb,
            "notes": notes,
            "log_x": log_x,
        },
    }


# ------------------------------------------------------------------------------------ placement
def _peer_seconds_per_step(robot, params, cost, bases, ref, n_cand: int, n_steps: int) -> float:
    """The per-sample Pinocchio + NumPy step (benchmarks.bench_kinematics.PinocchioStep), timed on
    ``n_cand`` candidates x ``n_steps`` steps along the reference: seconds per robot-step."""
    from benchmarks.bench_kinematics import PinocchioStep, _targets

    peer = PinocchioStep(robot, params, weight=cost.params.weight)
    _, _, T_S_G, _, v_S = _targets(robot, bases[:n_cand], ref)
    q = np.tile(robot.home, (n_cand, 1))
    t0 = time.perf_counter()
    for _ in range(n_steps):
        for b in range(n_cand):
            q[b], _ = peer.step(q[b], T_S_G[b], v_S[b], 0.01, 1.0)
    return (time.perf_counter() - t0) / (n_cand * n_steps)


def bench_scaling_placement() -> list[dict]:
    """The placement sweep (the default solver, gauss_newton on the eager steps, on B candidate bases
    tracking the synthetic reference) against the per-sample Pinocchio + NumPy step doing the same
    number of robot-steps. The peer is timed on min(B, 16) candidates x 20 steps and scaled by the
    robot-steps (a Python loop over candidates and steps: linear in both)."""
    from benchmarks.bench_kinematics import _grid_bases, _setup
    from lfd.kinematics.pmp import PMPParams, PMPSolver
    from lfd.placement.problem import base_matrix
    from lfd.testing.placement import synthetic_reference

    robot, cost = _setup()
    small = quick()
    Bs = [1, 3] if small else [1, 4, 16, 64, 256, 1024, 4096]
    L0 = 0.3 if small else 25.0
    Ls = [0.3, 0.6] if small else [2.5, 5.0, 10.0, 25.0, 50.0, 100.0]
    B0 = 3 if small else 100
    conv = {"converge_s": 0.2} if small else {}
    solver = PMPSolver(PMPParams(**conv))
    peer_params = PMPParams(law="pmp")
    n_cand, n_steps = (2, 2) if small else (16, 20)

    def point(B, duration):
        ref = synthetic_reference(duration=duration, rate=100.0)
        bases = np.resize(_grid_bases(ref), (B, 3))  # the 100-base grid, tiled beyond 100
        T = base_matrix(bases, -0.05)
        s, mb, r = _timed(lambda: solver.solve(robot, cost, T, ref))
        per = _peer_seconds_per_step(robot, peer_params, cost, bases, ref, min(B, n_cand), n_steps)
        return s, mb, r.robot_steps * per, r.robot_steps

    point(2, 0.3)  # warm-up (first-call allocations), not reported
    out = []
    for label, slug, xs, args in (
        ("number of bases", "placement_bases", Bs, lambda x: (x, L0)),
        ("reference length (s)", "placement_length", Ls, lambda x: (B0, x)),
    ):
        pts = [point(*args(x)) for x in xs]
        steps = [p[3] for p in pts]
        what = f"{L0:g} s reference at 100 Hz" if slug == "placement_bases" else f"{B0} bases, 100 Hz"
        out.append(
            _curve(
                f"placement sweep time vs {label}",
                slug,
                label,
                xs,
                "s",
                [p[0] for p in pts],
                [p[2] for p in pts],
                "lfd solver (gauss_newton, eager: the NumPy step up to 384 candidates, the torch step above; 1 thread)",
                "Pinocchio + NumPy per sample, same robot-steps (timed on a subset, scaled)",
                [p[1] for p in pts],
                None,
                f"{what}; robot-steps per point {steps}; bases beyond the 100-base grid repeat it; the peer's memory "
                f"is not measured at scale (it is timed on a subset)",
            )
        )
    return out


# --------------------------------------------------------------------------------------- replay
def _replay_plan(n_trials: int, small: bool):
    from benchmarks.bench_sim import _plan

    plan = _plan(n_trials=n_trials)
    if small:  # the first 0.5 s of the trial
        k = int(np.searchsorted(plan.t, plan.t[0] + 0.5)) + 1
        plan = replace(plan, t=plan.t[:k], q_hat=plan.q_hat[:k], qd_hat=plan.qd_hat[:k], d=plan.d[:k])
    return plan


def _bare_peer(plan, disp, workers):
    """The bare Python mj_step loop over the same trials on the same workers (bench_sim's replay peer),
    or None where this checkout's bench_sim has no pooled bare loop."""
    from benchmarks import bench_sim

    bare = getattr(bench_sim, "_bare_trials", None)
    if bare is None:
        return None
    from lfd.sim import pool as R

    R.init_worker(replace(plan, replay=plan.replay.model_copy(update={"log_rate_hz": 1000.0})))
    r = R._run_one((0, np.zeros(3)))
    tau, grip = r.tau, R._WORKER["grip"]
    return lambda: bare(plan, disp, tau, grip, workers)


def bench_scaling_replay() -> list[dict]:
    """Wall time of ``run_trials`` (the default engine, displaced trials from a fixed seed) against the
    bare Python mj_step loop on the same model, same trials, same workers (start-up included on both
    sides)."""
    from lfd.composition import discover
    from lfd.sim.displacement import sample_displacements
    from lfd.sim.pool import run_trials

    discover([])
    small = quick()
    cores = os.cpu_count() or 1
    Ns = [1, 2] if small else [1, 2, 4, 8, 16, 30]
    Ws = [1, 2] if small else sorted({1, 2, 4, 8, cores} & set(range(1, max(8, cores) + 1)))
    N0, W0 = (2, 1) if small else (30, min(30, cores))

    def point(n, w):
        plan = _replay_plan(n, small)
        disp = sample_displacements(plan.replay.displacement, n, np.random.default_rng(0))
        s, mb, res = _timed(lambda: run_trials(plan, disp, workers=w))
        peer = _bare_peer(plan, disp, w)
        ps, pmb, _ = _timed(peer) if peer else (None, None, None)
        return s, mb, ps, pmb, sum(r.success for r in res), sum(r.sim_s for r in res)

    out = []
    for label, slug, xs, args, what in (
        ("trials", "replay_trials", Ns, lambda x: (x, W0), f"{W0} worker(s)"),
        ("workers", "replay_workers", Ws, lambda x: (N0, x), f"{N0} trials"),
    ):
        pts = [point(*args(x)) for x in xs]
        peer = [p[2] for p in pts]
        out.append(
            _curve(
                f"replay wall time vs {label}",
                slug,
                label,
                xs,
                "s",
                [p[0] for p in pts],
                None if all(v is None for v in peer) else peer,
                "run_trials (the default engine)",
                "bare Python mj_step loop, logged torques, same workers",
                [p[1] for p in pts],
                None if all(v is None for v in peer) else [p[3] for p in pts],
                f"{what}; {cores} cores; simulated s per point {[round(p[5], 1) for p in pts]}; seated "
                f"{[p[4] for p in pts]}"
                + (
                    ""
                    if any(v is not None for v in peer)
                    else "; peer missing: this bench_sim has no pooled bare loop (_bare_trials)"
                ),
            )
        )
    return out


# ------------------------------------------------------------------------------------------ GMR
def bench_scaling_gmr() -> list[dict]:
    """GMM fit (ours: NumPy EM, time-binned start, tol 1e-3) against gmr.GMM.from_samples (k-means++,
    100 iterations max) on the same standardised data, vs samples (K = 16) and vs K (4 x 2500)."""
    import gmr

    from lfd.stats.dataset import build_demos
    from lfd.stats.gmr import GaussianMixtureRegression, Standardiser
    from lfd.testing.stats import synthetic_trajectories

    small = quick()
    Ns = [50, 100] if small else [250, 500, 1000, 2500, 5000, 10000]
    Ks = [2, 3] if small else [2, 4, 8, 16, 32]
    N0, K0 = (100, 3) if small else (2500, 16)
    reps = 1 if small else 3

    def point(n, K):
        xi = build_demos(synthetic_trajectories(4, n, rng=0)).xi
        Z = Standardiser.fit(xi)(xi)
        o = [
            _timed(lambda: GaussianMixtureRegression(K, init="time", tol=1e-3, coarse=1).fit(xi[:, 0], xi[:, 1:]))
            for _ in range(reps)
        ]
        p = [
            _timed(lambda: gmr.GMM(K, random_state=0).from_samples(Z, init_params="kmeans++", n_iter=100))
            for _ in range(reps)
        ]
        return (
            float(np.median([a[0] for a in o])),
            max(a[1] or 0 for a in o),
            float(np.median([a[0] for a in p])),
            max(a[1] or 0 for a in p),
            len(xi),
        )

    point(50, 2)  # warm-up, not reported
    out = []
    for label, slug, xs, args, what in (
        ("samples per trial (4 trials)", "gmr_samples", Ns, lambda x: (x, K0), f"K = {K0}"),
        ("components K", "gmr_components", Ks, lambda x: (N0, x), f"4 x {N0} samples"),
    ):
        pts = [point(*args(x)) for x in xs]
        out.append(
            _curve(
                f"GMM fit time vs {label}",
                slug,
                label,
                xs,
                "s",
                [p[0] for p in pts],
                [p[2] for p in pts],
                "lfd GaussianMixtureRegression (NumPy EM, init=time)",
                "gmr GMM.from_samples",
                [p[1] for p in pts],
                [p[3] for p in pts],
                f"{what}; 8 features; median of {reps}; samples per point {[p[4] for p in pts]}",
            )
        )
    return out


if __name__ == "__main__":
    import json

    for fn in (bench_scaling_placement, bench_scaling_replay, bench_scaling_gmr):
        print(json.dumps(fn(), indent=1))
