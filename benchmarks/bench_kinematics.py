"""Kinematics / placement benchmarks: the batched PMP robot-step, the 100-base sweep, the situated replay's
re-solve.

One robot-step = FK + J + Hessian + cost gradient (-det(J J^T), trace identity) + one PMP update
(attractor, feedforward, null-space projection, velocity/position limits) for one candidate at one
substep, the target already in the candidate's {S} (the solver computes the targets in chunks).
Ours: the backend the default solve picks at that batch size (no compiler: NumPy batch-last up to
384 candidates, eager torch above) and the compiled torch step (inductor CPU, candidates on the last
axis), B = 100 and 1000 (compiled also 4096), 1 thread, float64.
Peer: a straightforward per-sample Pinocchio + NumPy implementation of the same step (Pinocchio FK
and frame Jacobian, the analytic Hessian formula in NumPy, np.linalg.solve, pin.log3), looping over
the candidates in Python. ``pinocchio_step`` is also checked against ours in
tests/kinematics/test_bench_peer.py.

    python -m benchmarks.run -k kinematics
"""

from __future__ import annotations

import os
import time

import numpy as np


def _setup():
    import torch

    import lfd.kinematics.costs  # noqa: F401
    import lfd.kinematics.pmp  # noqa: F401
    from lfd.kinematics.costs import make_cost
    from lfd.kinematics.robot import load_robot

    torch.set_num_threads(1)
    robot = load_robot()
    cost = make_cost({"name": "manipulability"}, robot)
    return robot, cost


def _grid_bases(ref):
    from lfd.placement.optimisers import GridOptimiser, GridParams

    bases, _ = GridOptimiser(GridParams()).grid_bases(ref.p[:, :2].mean(0))
    return bases


# ------------------------------------------------------------------------------------------ peer
class PinocchioStep:
    """Per-sample Pinocchio + NumPy PMP step, the same law as lfd.kinematics.pmp_law."""

    def __init__(self, robot, params, weight: float):
        import pinocchio as pin

        self.pin = pin
        self.model = pin.buildModelFromXML(robot.urdf_text)
        # the tool frame {E} from robot.tool_xyz/rpy, on the flange
        fl = self.model.getFrameId(robot.cfg.tool_link)
        f = self.model.frames[fl]
        T_F_E = pin.SE3(robot.T_F_E[:3, :3].copy(), robot.T_F_E[:3, 3].copy())
        self.fid = self.model.addFrame(
            pin.Frame("lfd_tool", f.parentJoint, fl, f.placement * T_F_E, pin.FrameType.OP_FRAME)
        )
        self.data = self.model.createData()
        self.p = params
        self.w = weight
        self.lo, self.hi, self.qd_max = robot.q_lower, robot.q_upper, robot.qd_max
        self.A = np.full(7, float(params.gains)) if isinstance(params.gains, (int, float)) else np.asarray(params.gains)
        self.idx = [(self.model.joints[j].idx_q, self.model.joints[j].nq) for j in range(1, self.model.njoints)]
        self.low = np.arange(7)[None, :] < np.arange(7)[:, None]  # [i, j]: j < i

    def qpin(self, q):
        out = np.zeros(self.model.nq)
        for k, (iq, nq) in enumerate(self.idx):
            if nq == 2:
                out[iq], out[iq + 1] = np.cos(q[k]), np.sin(q[k])
            else:
                out[iq] = q[k]
        return out

    def step(self, q, T_S_G, v_S, dt, k_h):
        """One candidate: q (7,), target T_S_G (4,4) and twist v_S (6,) in {S}. Returns q_next, qd."""
        pin, model, data, P = self.pin, self.model, self.data, self.p
        qp = self.qpin(q)
        pin.computeJointJacobians(model, data, qp)  # includes forward kinematics
        pin.updateFramePlacement(model, data, self.fid)
        J = pin.getFrameJacobian(model, data, self.fid, pin.LOCAL_WORLD_ALIGNED)
        M = data.oMf[self.fid]
        R, p = M.rotation, M.translation
        Jv, z = J[:3], J[3:]
        # Hessian H[:, i, j] = dJ_i/dq_j
        zi = np.repeat(z.T[:, None, :], 7, 1)  # [i, j] -> z_i
        zj = np.repeat(z.T[None, :, :], 7, 0)  # [i, j] -> z_j
        Jvi = np.repeat(Jv.T[:, None, :], 7, 1)
        Jvj = np.repeat(Jv.T[None, :, :], 7, 0)
        low = self.low[..., None]
        Hw = np.where(low, np.cross(zj, zi), 0.0)
        Hv = np.cross(np.where(low, zj, zi), np.where(low, Jvi, Jvj))
        H = np.concatenate([Hv, Hw], -1).transpose(2, 0, 1)  # (6, i, j)
        AA = J @ J.T
        det = np.linalg.det(AA)
        K = np.linalg.solve(AA, J)
        g = -2.0 * self.w * det * np.einsum("ri,rij->j", K, H)
        e_p = T_S_G[:3, 3] - p
        r = pin.log3(R.T @ T_S_G[:3, :3])
        e_r = R @ r
        Pi = np.concatenate([P.k_l * e_p, P.k_r * e_r])
        qd_task = self.A * (J.T @ Pi)
        if P.feedforward:
            qd_task = qd_task + K.T @ v_S
        qd_null = -k_h * self.A * g
        if P.project_cost:
            qd_null = qd_null - K.T @ (J @ qd_null)
        alpha = 1.0
        for i in range(7):
            if qd_null[i] > 0:
                alpha = min(alpha, (self.qd_max[i] - qd_task[i]) / qd_null[i])
            elif qd_null[i] < 0:
                alpha = min(alpha, (-self.qd_max[i] - qd_task[i]) / qd_null[i])
        alpha = max(alpha, 0.0)
        qd = qd_task + alpha * qd_null
        ratio = np.max(np.abs(qd) / self.qd_max)
        if ratio > 1:
            qd = qd / ratio
        return np.clip(q + dt * qd, self.lo, self.hi), qd


def _targets(robot, bases, ref):
    """Per-candidate target T_S_G and twist v_S for the first reference interval."""
    from lfd.placement.problem import base_matrix

    T_R_S = base_matrix(bases, -0.05)
    T_S_R = np.linalg.inv(T_R_S)
    T_R_G = np.eye(4)
    T_R_G[:3, :3], T_R_G[:3, 3] = ref.R[0], ref.p[0]
    T_S_G = T_S_R @ T_R_G
    v_R = np.concatenate([(ref.p[1] - ref.p[0]) / (ref.t[1] - ref.t[0]), np.zeros(3)])
    v_S = np.concatenate([T_S_R[:, :3, :3] @ v_R[:3], T_S_R[:, :3, :3] @ v_R[3:]], 1)
    return T_R_S, T_S_R, T_S_G, v_R, v_S


def _step_args(backend, robot, bases, ref, params):
    """q and the step's other arguments (targets in {S}, dt, -k_h A, ff) in ``backend``'s layout."""
    import torch

    B = len(bases)
    T_R_S, T_S_R, T_S_G, v_R, v_S = _targets(robot, bases, ref)
    q = backend.state(np.tile(robot.home, (B, 1)))
    pG, RG = T_S_G[:, :3, 3], T_S_G[:, :3, :3]
    if backend.batch_last:
        pG, RG, v = pG.T.copy(), RG.transpose(1, 2, 0).copy(), v_S.T.copy()
    else:
        v = v_S
    if backend.name != "numpy":
        pG, RG, v = (torch.as_tensor(x) for x in (pG, RG, v))
    return q, (pG, RG, v, 0.0025, backend.gains(np.ones(B)), 1.0), T_S_G, v_S


def _rates(fn, q, args, B, n, reps=5):
    """Median robot-steps per wall second and per CPU second of this thread over ``reps`` runs of
    ``n`` steps (the CPU may be shared: the CPU-time rate is what a core of its own would give,
    cache sharing aside)."""
    import torch

    wall, cpu = [], []
    with torch.no_grad(), np.errstate(divide="ignore"):
        for _rep in range(reps):
            qq = q
            t0, c0 = time.perf_counter(), time.thread_time()
            for _ in range(n):
                qq = fn(qq, *args)[0]
            wall.append(B * n / (time.perf_counter() - t0))
            cpu.append(B * n / max(time.thread_time() - c0, 1e-9))
    return float(np.median(wall)), float(np.median(cpu))


def _rate(fn, q, args, B, n, reps=5):
    """Median robot-steps/s over ``reps`` runs of ``n`` steps (the CPU may be shared)."""
    return _rates(fn, q, args, B, n, reps)[0]


def _peer_rates(robot, params, cost, T_S_G, v_S, reps=5, n=3, B=100):
    """The peer's (wall, CPU-time) robot-steps/s, as :func:`_rates`."""
    peer = PinocchioStep(robot, params, weight=cost.params.weight)
    qn = np.tile(robot.home, (B, 1))
    wall, cpu = [], []
    for _rep in range(reps):
        t0, c0 = time.perf_counter(), time.thread_time()
        for _ in range(n):
            for b in range(B):
                qn[b], _ = peer.step(qn[b], T_S_G[b], v_S[b], 0.0025, 1.0)
        wall.append(B * n / (time.perf_counter() - t0))
        cpu.append(B * n / max(time.thread_time() - c0, 1e-9))
    return float(np.median(wall)), float(np.median(cpu))


def _peer_rate(robot, params, cost, T_S_G, v_S, reps=5, n=3, B=100):
    return _peer_rates(robot, params, cost, T_S_G, v_S, reps, n, B)[0]


def bench_robot_steps() -> list[dict]:
    """One robot-step at B = 100 and B = 1000: the backend the default solve picks (no compiler), the
    other eager one, and the compiled step, against the per-sample Pinocchio + NumPy peer, all in this
    process, interleaved, medians of 5."""
    import torch

    from lfd.kinematics.pmp import PMPParams, PMPSolver, choose_backend
    from lfd.testing.placement import synthetic_reference

    robot, cost = _setup()
    params = PMPParams(law="pmp")  # the peer's law; a gauss_newton step costs the same
    ref = synthetic_reference()
    grid = _grid_bases(ref)
    solver = PMPSolver(params.model_copy(update={"compile": True}))
    compiled_ok = solver._compiled_ok(robot, cost)
    eager = {name: solver.backend(robot, cost, name) for name in ("numpy", "torch")}
    compiled = solver.backend(robot, cost, "compiled" if compiled_ok else "torch")
    out, warm = {}, 0.0
    for B in (100, 1000, 4096):
        bases = np.resize(grid, (B, 3))
        q, args, T_S_G, v_S = _step_args(compiled, robot, bases, ref, params)
        t0 = time.perf_counter()
        with torch.no_grad():
            for _ in range(3):
                compiled.step(q, *args)
        warm = max(warm, time.perf_counter() - t0)
        n = {100: 300, 1000: 40, 4096: 10}[B]
        c_wall, c_cpu = _rates(compiled.step, q, args, B, n)
        out[B] = {"compiled": c_wall, "compiled_cpu": c_cpu}
        if B < 4096:
            for name, b in eager.items():
                qe, ae, _, _ = _step_args(b, robot, bases, ref, params)
                out[B][name], out[B][name + "_cpu"] = _rates(b.step, qe, ae, B, n)
        if B == 100:
            peer, peer_cpu = _peer_rates(robot, params, cost, T_S_G, v_S)
    how = "compiled" if compiled_ok else "compile fell back to eager"
    rows = []
    for B in (100, 1000):
        o = out[B]
        default = choose_backend(cost, params, B, False)
        other = "torch" if default == "numpy" else "numpy"
        rows.append(
            {
                "name": f"PMP robot-steps/s, B={B} (the default eager backend vs per-sample Pinocchio+NumPy)",
                "ours": o[default],
                "peer": peer,
                "peer_name": "Pinocchio + NumPy, per sample",
                "unit": "robot-steps/s",
                "higher_is_better": True,
                "notes": f"default backend at B={B}: {default}; float64, 1 thread, medians of 5, same process; per CPU "
                f"second of the thread: ours {o[default + '_cpu']:.0f}, peer {peer_cpu:.0f} "
                f"({o[default + '_cpu'] / peer_cpu:.1f}x); the {other} backend {o[other]:.0f}/s; {how}: "
                f"{o['compiled']:.0f}/s ({o['compiled'] / peer:.1f}x the peer); compile/cache load {warm:.1f} s",
            }
        )
    for B in (1000, 4096):
        rows.append(
            {
                "name": f"PMP robot-steps/s, B={B} (compiled torch vs per-sample Pinocchio+NumPy)",
                "ours": out[B]["compiled"],
                "peer": peer,
                "peer_name": "Pinocchio + NumPy, per sample (B=100)",
                "unit": "robot-steps/s",
                "higher_is_better": True,
                "notes": f"{how}, candidates on the last axis (vectorised across them); per CPU second of the "
                f"thread (load-independent): ours {out[B]['compiled_cpu']:.0f}, peer {peer_cpu:.0f} "
                f"({out[B]['compiled_cpu'] / peer_cpu:.1f}x); float64, 1 thread; target >= 1 M/s "
                f"and >= 100x; medians of 5",
            }
        )
    return rows


def bench_robot_steps_per_robot(rounds: int = 5) -> list[dict]:
    """One robot-step of the 7-DoF Panda and the 6-DoF UR5e beside the Gen3's at the same batch (B = 100: the
    NumPy backend the default solve picks; B = 1000: eager torch), each from its home towards the same
    targets, the robots interleaved in each of ``rounds`` rounds, medians; issue 28's target: within 1.2x
    of the Gen3's rate."""
    import torch

    from lfd.kinematics.costs import make_cost
    from lfd.kinematics.pmp import PMPParams, PMPSolver, choose_backend
    from lfd.kinematics.robot import load_robot
    from lfd.testing.placement import synthetic_reference

    torch.set_num_threads(1)
    params = PMPParams(law="pmp")
    ref = synthetic_reference()
    grid = _grid_bases(ref)
    solver = PMPSolver(params)
    robots = {name: load_robot({"name": name}) for name in ("gen3", "panda", "ur5e")}
    rows = []
    for B in (100, 1000):
        bases = np.resize(grid, (B, 3))
        n = {100: 300, 1000: 40}[B]
        steps, rates = {}, {k: ([], []) for k in robots}
        for name, robot in robots.items():
            cost = make_cost({"name": "manipulability"}, robot)
            backend = solver.backend(robot, cost, choose_backend(cost, params, B, False))
            q, args, _, _ = _step_args(backend, robot, bases, ref, params)
            steps[name] = (backend, q, args)
        for _ in range(rounds):
            for name, (backend, q, args) in steps.items():
                wall, cpu = _rates(backend.step, q, args, B, n, reps=1)
                rates[name][0].append(wall)
                rates[name][1].append(cpu)
        med = {k: (float(np.median(w)), float(np.median(c))) for k, (w, c) in rates.items()}
        for name in ("panda", "ur5e"):
            rows.append(
                {
                    "name": f"PMP robot-steps/s, B={B}, robot={name} ({robots[name].n}-DoF) vs the Gen3 (7-DoF)",
                    "ours": med[name][0],
                    "peer": med["gen3"][0],
                    "peer_name": "robot=gen3, same batch and backend",
                    "unit": "robot-steps/s",
                    "higher_is_better": True,
                    "notes": f"backend {steps[name][0].name}; float64, 1 thread, the robots interleaved in {rounds} "
                    f"rounds of {n} steps, medians; per CPU second of the thread: {name} {med[name][1]:.0f}, gen3 "
                    f"{med['gen3'][1]:.0f} ({med[name][1] / med['gen3'][1]:.2f}x); target: >= 1/1.2 = 0.83x",
                }
            )
    return rows


def bench_sweep(rounds: int = 3) -> list[dict]:
    """The paper's sweep: 100 bases x a 25 s reference at 100 Hz. Ours: the default solver
    (gauss_newton, a step per sample, the NumPy backend); peer: the first-order PMP law on the torch
    eager backend (4 substeps per sample, 3 s convergence at 2.5 ms). Also: gauss_newton on the torch
    eager backend, with gn_stride=2, and the pmp law on the NumPy backend. Medians of ``rounds`` interleaved
    rounds, same process, of the wall time and of the solving thread's CPU time (what a core of its own
    would give)."""
    from lfd.kinematics.pmp import PMPParams, PMPSolver
    from lfd.placement.problem import base_matrix
    from lfd.testing.placement import synthetic_reference

    robot, cost = _setup()
    ref = synthetic_reference(duration=25.0, rate=100.0)
    bases = _grid_bases(ref)
    T = base_matrix(bases, -0.05)

    load0 = os.getloadavg()[0]
    solvers = {
        "ours": PMPSolver(PMPParams()),
        "stride2": PMPSolver(PMPParams(gn_stride=2)),
        "torch_every": PMPSolver(PMPParams(gn_stride=1)).with_backend("torch"),
        "peer": PMPSolver(PMPParams(law="pmp")).with_backend("torch"),
        "pmp_numpy": PMPSolver(PMPParams(law="pmp")),
    }
    times, cpu, res = {k: [] for k in solvers}, {k: [] for k in solvers}, {}
    for r in range(rounds):
        for name, s in solvers.items():
            if name == "pmp_numpy" and r:
                continue
            t0, c0 = time.perf_counter(), time.thread_time()
            res[name] = s.solve(robot, cost, T, ref)
            times[name].append(time.perf_counter() - t0)
            cpu[name].append(time.thread_time() - c0)
    med = {k: float(np.median(v)) for k, v in times.items()}
    mcpu = {k: float(np.median(v)) for k, v in cpu.items()}
    r_o, r_p, r_e = res["ours"], res["peer"], res["torch_every"]
    ko = np.linalg.norm(bases[:, None, :2] - np.concatenate([np.zeros((1, 2)), ref.p[:, :2]])[None], axis=-1).min(1)
    feas = {k: (r.error_max()[0] <= 1e-3) & ~r.limit_hit & (ko >= 0.2) for k, r in res.items()}
    best = {k: int(np.nanargmax(np.where(f, res[k].manipulability.mean(1), np.nan))) for k, f in feas.items()}
    both = feas["ours"] & feas["torch_every"]
    dq = np.abs(r_o.q - r_e.q)[both].max()
    dq2 = np.abs(res["stride2"].q - r_e.q)[feas["stride2"] & both].max()
    m_e = r_e.manipulability.mean(1)[both]
    ds2 = np.max(np.abs(res["stride2"].manipulability.mean(1)[both] - m_e) / m_e)
    rounds_s = ", ".join(f"{k} {[round(x, 2) for x in v]}" for k, v in times.items())
    load = (
        f"per CPU second of the solving thread (load-independent): ours {mcpu['ours']:.3f} s, peer "
        f"{mcpu['peer']:.2f} s ({mcpu['peer'] / mcpu['ours']:.1f}x); 1-min load average {load0:.1f} -> "
        f"{os.getloadavg()[0]:.1f} on {os.cpu_count()} cores"
    )
    return [
        {
            "name": "100-base sweep, 25 s reference at 100 Hz (default solver vs the first-order law, eager)",
            "ours": med["ours"],
            "peer": med["peer"],
            "peer_name": "pmp law, 4 substeps, torch eager backend",
            "unit": "s",
            "higher_is_better": False,
            "notes": f"default: gauss_newton, a step per sample, the NumPy backend, {r_o.robot_steps} "
            f"robot-steps; peer {r_p.robot_steps}; no compilation on either side; gauss_newton on the "
            f"torch eager backend {med['torch_every']:.2f} s ({med['peer'] / med['torch_every']:.1f}x), "
            f"max |dq| to it on the feasible bases {dq:.1g} rad; gn_stride=2 {med['stride2']:.2f} s "
            f"({med['peer'] / med['stride2']:.1f}x; max |dq| {dq2:.2g} rad, score {ds2:.1e} relative); "
            f"pmp law on the NumPy backend {med['pmp_numpy']:.1f} s; bases tracked <= 1 mm (keep-out "
            f"applied): {int(feas['ours'].sum())} vs {int(feas['torch_every'].sum())} (torch), the same "
            f"best base: {best['ours'] == best['torch_every'] == best['stride2']}; medians "
            f"of {rounds} interleaved rounds ({rounds_s}); {load}",
        }
    ]


def bench_placement_stage() -> list[dict]:
    """The whole placement (grid + refinement + the chosen base's final solve) against the grid alone,
    default configuration, on the synthetic 25 s reference: the refinement's share."""
    from lfd.composition import compose_checked, discover
    from lfd.stages.placement import solve_placement
    from lfd.testing.placement import synthetic_reference

    discover([])
    cfg = compose_checked(["progress=false"])
    ref = synthetic_reference(duration=25.0, rate=100.0)
    t0 = time.perf_counter()
    _, summary, _ = solve_placement(cfg, ref, np.random.default_rng(0))
    total = time.perf_counter() - t0
    return [
        {
            "name": "placement stage (grid + CMA-ES + final) vs the 100-base grid alone, default config",
            "ours": total,
            "peer": summary["sweep_s"],
            "peer_name": "the grid sweep alone (same run)",
            "unit": "s",
            "higher_is_better": True,
            "notes": f"ratio = stage / grid (target <= 3); refine {summary['refine_s']:.1f} s in "
            f"{summary['refine_rounds']} round(s); compile {summary['compile_s']:.1f} s; chosen base "
            f"{summary['best']}, score {summary['best_score']:.5f}",
        }
    ]


def bench_situations_resolve(n: int = 30, n_alone: int = 8, rounds: int = 2) -> list[dict]:
    """The situated replay's re-solve (``replay.situations``): n trials, each its own base (the receptacle
    moved 100 mm, the base with it) and its own reference (the scripted box-in-box path moved with a box
    20 mm / 15 deg away, as ``oracle`` does), warm-started from the nominal first posture. Ours: all n in
    one batched solve (lfd.sim.situation_references.Resolver.many); peer: one solve per trial (what ran before), on
    n_alone of them. Seconds per trial, medians of ``rounds`` interleaved rounds, same process."""
    from types import SimpleNamespace

    from lfd import registry
    from lfd.composition import discover
    from lfd.geometry import se3_inv
    from lfd.kinematics.robot import robot_config
    from lfd.sim.config import ReplayConfig, Situations
    from lfd.sim.situation_frames import box_frame, draw_situations, frames_for
    from lfd.sim.situation_references import Resolver, oracle_reference
    from lfd.testing.replay import scripted_task
    from lfd.world.markers import MarkersConfig
    from lfd.world.task import TaskConfig

    discover([])
    task, robot_cfg = TaskConfig(), robot_config()
    placement, ref = scripted_task(task, robot_cfg)
    replay = ReplayConfig(situations=Situations(enabled=True, held_mm=20, held_yaw_deg=15, fixed_mm=100, observe=False))
    cfg = SimpleNamespace(
        task=task,
        robot=robot_cfg,
        replay=replay,
        markers=MarkersConfig(),
        cost=registry.validate_section("cost", {"name": "manipulability"}),
        solver=registry.validate_section("solver", {"name": "pmp"}),
        base_optimiser=registry.validate_section("base_optimiser", {"name": "grid"}),
        demos=registry.validate_section("demos", {"name": "synthetic"}),
    )
    from lfd.testing.replay import scripted_plan

    plan = scripted_plan(placement, task, robot_cfg, replay)
    rng = np.random.default_rng(0)
    frames = [
        frames_for(cfg, plan, placement.T_R_S, s, np.zeros(3), rng) for s in draw_situations(replay.situations, n, rng)
    ]
    nominal = box_frame(task, task.part_start)
    refs = [oracle_reference(ref, ts.B0_obs @ se3_inv(nominal), task, replay) for ts in frames]
    bases = [ts.T_R_S_est for ts in frames]
    resolve = Resolver(cfg, placement.q[0])
    resolve(refs[0], bases[0])  # warm
    t_many, t_one, many, alone = [], [], None, []
    for _ in range(rounds):
        t0 = time.perf_counter()
        many = resolve.many(refs, bases)
        t_many.append((time.perf_counter() - t0) / n)
        t0 = time.perf_counter()
        alone = [resolve(r, T) for r, T in zip(refs[:n_alone], bases[:n_alone])]
        t_one.append((time.perf_counter() - t0) / n_alone)
    dq = max(float(np.abs(a[0] - b[0]).max()) for a, b in zip(alone, many))
    de = max(abs(a[2]["track_err_mm_max"] - b[2]["track_err_mm_max"]) for a, b in zip(alone, many))
    same = all(a[1] == b[1] for a, b in zip(alone, many))
    ok = sum(m[1] == "ok" for m in many)
    return [
        {
            "name": f"situated replay re-solve, {n} trials at one base each ({len(ref.t)} samples): one batch "
            "vs one solve per trial",
            "ours": float(np.median(t_many)),
            "peer": float(np.median(t_one)),
            "peer_name": "one solve per trial (before)",
            "unit": "s per trial",
            "higher_is_better": False,
            "notes": f"{ok}/{n} feasible; largest joint difference to the separate solves {dq:.1g} rad, in the "
            f"tracking error {de:.1g} mm, the same verdicts: {same}; peer on {n_alone} of the trials; "
            f"medians of {rounds} interleaved rounds (batch {[round(x, 3) for x in t_many]}, alone "
            f"{[round(x, 3) for x in t_one]})",
        }
    ]


if __name__ == "__main__":
    import json

    for fn in (bench_robot_steps, bench_sweep, bench_placement_stage, bench_situations_resolve):
        print(json.dumps(fn(), indent=1))
