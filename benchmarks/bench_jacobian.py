"""Batched Jacobian and kinematic-Hessian throughput of lfd.kinematics against Pinocchio.

Ours: the hand-fused float64 torch kernel (``RobotModel.kernel``: FK + geometric Jacobian of the
tool frame {E}, + the analytic Hessian H[:, :, i, j] = dJ_i/dq_j) on a batch of B = 100
configurations in one call, eager and under ``torch.compile``; also the pytorch-kinematics path
(``RobotModel.jacobian``). Peer: Pinocchio on the same URDF (the project's, with the same tool frame
added), one configuration at a time in a Python loop, as a user of its Python API would batch:
``computeJointJacobians`` + ``updateFramePlacement`` + ``getFrameJacobian`` (LOCAL_WORLD_ALIGNED),
and ``computeJointJacobians`` + ``computeJointKinematicHessians`` + ``getJointKinematicHessian``.
Both sides use one thread. Before timing, ours is checked against Pinocchio on the same samples.

    python -m benchmarks.run -k jacobian
"""

from __future__ import annotations

import time

import numpy as np

B = 100


def _best_rate(fn, per_call: int, reps: int = 5, min_s: float = 0.2) -> float:
    """Best of ``reps`` of (items per second), each rep long enough to time (>= min_s)."""
    fn()
    t0 = time.perf_counter()
    fn()
    once = max(time.perf_counter() - t0, 1e-6)
    n = max(1, int(min_s / once))
    best = 0.0
    for _ in range(reps):
        t0 = time.perf_counter()
        for _ in range(n):
            fn()
        best = max(best, per_call * n / (time.perf_counter() - t0))
    return best


def _setup():
    import pinocchio as pin
    import torch

    from lfd.kinematics.robot import load_robot

    torch.set_num_threads(1)
    robot = load_robot()
    rng = np.random.default_rng(0)
    lo, hi = np.maximum(robot.q_lower, -np.pi), np.minimum(robot.q_upper, np.pi)
    q = rng.uniform(lo, hi, size=(B, 7))
    model = pin.buildModelFromXML(robot.urdf_text)
    fl = model.getFrameId(robot.cfg.tool_link)
    f = model.frames[fl]
    T_F_E = pin.SE3(robot.T_F_E[:3, :3].copy(), robot.T_F_E[:3, 3].copy())
    fid = model.addFrame(pin.Frame("lfd_tool", f.parentJoint, fl, f.placement * T_F_E, pin.FrameType.OP_FRAME))
    data = model.createData()
    idx = [(model.joints[j].idx_q, model.joints[j].nq) for j in range(1, model.njoints)]
    qp = np.zeros((B, model.nq))
    for k, (iq, nq) in enumerate(idx):  # continuous joints are (cos, sin) pairs in Pinocchio
        if nq == 2:
            qp[:, iq], qp[:, iq + 1] = np.cos(q[:, k]), np.sin(q[:, k])
        else:
            qp[:, iq] = q[:, k]
    return robot, q, pin, model, data, fid, qp, model.njoints - 1


def bench_jacobian() -> list[dict]:
    import torch

    robot, q, pin, model, data, fid, qp, last = _setup()
    kin = robot.kernel
    qt = torch.as_tensor(q)
    LWA = pin.LOCAL_WORLD_ALIGNED

    def ours_J():
        R, p, z, o = kin.fk(qt)
        return kin.jacobian(z, o, p)

    def ours_H():
        J = ours_J()
        return J, kin.hessian(J)

    def pin_J():
        out = np.empty((B, 6, 7))
        for b in range(B):
            pin.computeJointJacobians(model, data, qp[b])
            pin.updateFramePlacement(model, data, fid)
            out[b] = pin.getFrameJacobian(model, data, fid, LWA)
        return out

    def pin_H():
        out = np.empty((B, 6, 7, 7))
        for b in range(B):
            pin.computeJointJacobians(model, data, qp[b])
            pin.computeJointKinematicHessians(model, data, qp[b])
            Hp = np.asarray(pin.getJointKinematicHessian(model, data, last, LWA))
            out[b] = Hp.ravel(order="K").reshape(7, 7, 6).transpose(2, 1, 0)  # Fortran order -> [row, i, j]
        return out

    with torch.no_grad():
        # the same numbers first: J of {E} to round-off; H's angular block (point-free; Pinocchio's
        # linear rows refer to the last joint's origin, ours to {E}: the same amount of work)
        J, H = ours_H()
        dJ = float(np.abs(J.numpy() - pin_J()).max())
        dH = float(np.abs(H[:, 3:].numpy() - pin_H()[:, 3:]).max())
        assert dJ < 1e-10 and dH < 1e-10, (dJ, dH)
        r = {"J": _best_rate(ours_J, B), "H": _best_rate(ours_H, B)}
        r["J_pk"] = _best_rate(lambda: robot.jacobian(qt), B)
        t0 = time.perf_counter()
        cJ = torch.compile(ours_J, dynamic=False, fullgraph=True)
        cH = torch.compile(ours_H, dynamic=False, fullgraph=True)
        cJ(), cH()
        compile_s = time.perf_counter() - t0
        torch.testing.assert_close(cH()[1], H, atol=1e-12, rtol=0)
        r["J_c"] = _best_rate(cJ, B)
        r["H_c"] = _best_rate(cH, B)
    peer_J = _best_rate(pin_J, B, reps=3)
    peer_H = _best_rate(pin_H, B, reps=3)
    common = (
        f"B={B} random q in the limits, float64, 1 thread, best of 5 (peer 3); checked equal to Pinocchio "
        f"(J {dJ:.0e}, H angular block {dH:.0e})"
    )
    pin_j = "Pinocchio computeJointJacobians + getFrameJacobian, per-sample loop"
    pin_h = (
        "Pinocchio computeJointJacobians + computeJointKinematicHessians + getJointKinematicHessian, per-sample loop"
    )
    e = dict(unit="samples/s", higher_is_better=True)
    return [
        {
            "name": "Jacobian (FK + J of {E}), B=100, fused torch eager",
            "ours": r["J"],
            "peer": peer_J,
            "peer_name": pin_j,
            "notes": f"one batched call; {common}",
            **e,
        },
        {
            "name": "Jacobian (FK + J of {E}), B=100, fused torch compiled",
            "ours": r["J_c"],
            "peer": peer_J,
            "peer_name": pin_j,
            "notes": f"torch.compile (inductor CPU) {compile_s:.1f} s for J and H together, not included; same samples",
            **e,
        },
        {
            "name": "Jacobian (FK + J), B=100, pytorch-kinematics (RobotModel.jacobian)",
            "ours": r["J_pk"],
            "peer": peer_J,
            "peer_name": pin_j,
            "notes": "the library path the fused kernel replaces in the solver; same samples",
            **e,
        },
        {
            "name": "kinematic Hessian (FK + J + H), B=100, fused torch eager",
            "ours": r["H"],
            "peer": peer_H,
            "peer_name": pin_h,
            "notes": f"analytic H (6x7x7 per sample) from J; {common}",
            **e,
        },
        {
            "name": "kinematic Hessian (FK + J + H), B=100, fused torch compiled",
            "ours": r["H_c"],
            "peer": peer_H,
            "peer_name": pin_h,
            "notes": f"torch.compile {compile_s:.1f} s (with J) not included; same samples",
            **e,
        },
    ]


if __name__ == "__main__":
    import json

    print(json.dumps(bench_jacobian(), indent=1))
