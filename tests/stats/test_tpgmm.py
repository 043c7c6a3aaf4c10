"""The tpgmm regressor: the product of the frame-wise Gaussians against a plain one, a single
demonstration moved rigidly, orientations near 180 deg, new box starts, the stored model, bad input."""

import dataclasses

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

import lfd.stats.tpgmm  # noqa: F401  (registers tpgmm)
import lfd.stats.tpgmm_product
from lfd import registry
from lfd.errors import ConfigError, InputError
from lfd.geometry import rot_x, rot_z, se3_inv, so3_angle, so3_exp, so3_log
from lfd.stats.reference import regress
from lfd.stats.tpgmm import nominal_frames, regenerate
from lfd.stats.tpgmm_product import FrameGaussians, move, product
from lfd.testing.frames import BOX_NOMINAL, box_frame, framed_trajectories
from lfd.testing.stats import synthetic_trajectories
from lfd.types import TaskFrames
from lfd.world.task import TaskConfig


def _tpgmm(frames_art, query=None, **kw):
    reg = registry.build("regressor", {"name": "tpgmm", "figures": False, **kw})
    reg.task_frames = frames_art
    reg.query_frames = query
    return reg


@pytest.fixture(scope="module")
def framed():
    trajs, frames = framed_trajectories(6, 1000, rng=2)
    reg = _tpgmm(frames, nominal_frames(TaskConfig()))
    res = regress(reg, trajs, seed=0)
    return trajs, frames, reg, res


# ------------------------------------------------------------------------------------------------
# an independent product: one time step at a time, scipy rotations, Jacobians by finite differences
def _exp(v):
    return Rotation.from_rotvec(v).as_matrix()


def _log(R):
    return Rotation.from_matrix(R).as_rotvec()


def _num_jac(f, x0, h=1e-6):
    y0 = f(x0)
    J = np.empty((len(y0), len(x0)))
    for k in range(len(x0)):
        dx = np.zeros(len(x0))
        dx[k] = h
        J[:, k] = (f(x0 + dx) - f(x0 - dx)) / (2 * h)
    return J


def plain_product(means, covs, C, frames):
    """means (P, 7), covs (P, 7, 7): each frame's GMR in its chart [p, r, d], R = C_j exp(r); frames (P, 4, 4)."""
    P = len(means)
    gs = []
    for j in range(P):
        A, b = frames[j][:3, :3], frames[j][:3, 3]
        m = means[j]
        Rj = A @ C[j] @ _exp(m[3:6])
        pj = A @ m[:3] + b

        def to_global(z, A=A, b=b, Rj=Rj, j=j):  # [p, r, d] of the chart -> [p, delta at Rj, d]
            return np.concatenate([A @ z[:3] + b, _log(Rj.T @ A @ C[j] @ _exp(z[3:6])), z[6:]])

        J = _num_jac(to_global, m)
        gs.append((pj, Rj, m[6], J @ covs[j] @ J.T))
    x = gs[0][1]
    for _ in range(30):
        info, vec = np.zeros((7, 7)), np.zeros(7)
        for pj, Rj, dj, Sj in gs:

            def seen_from_x(u, Rj=Rj, x=x):  # delta at Rj -> the tangent at x
                return _log(x.T @ Rj @ _exp(u))

            G = np.eye(7)
            G[3:6, 3:6] = _num_jac(seen_from_x, np.zeros(3))
            Sx = G @ Sj @ G.T
            mj = np.concatenate([pj, _log(x.T @ Rj), [dj]])
            Li = np.linalg.inv(Sx)
            info += Li
            vec += Li @ mj
        mu = np.linalg.solve(info, vec)
        x = x @ _exp(mu[3:6])
        if np.abs(mu[3:6]).max() < 1e-13:
            break
    return mu[:3], x, mu[6], np.linalg.inv(info)


@pytest.mark.parametrize("tight", [True, False])
def test_product_matches_a_plain_implementation(framed, tight, monkeypatch):
    """Iterated to convergence the two agree to round-off; the default stopping rule (last rotation
    update < 1e-5 rad) leaves micrometres and thousandths of a degree (frames far outside the demonstrated)."""
    if tight:
        monkeypatch.setattr(lfd.stats.tpgmm_product, "PRODUCT_TOL", 1e-14)
        monkeypatch.setattr(lfd.stats.tpgmm_product, "PRODUCT_ITERS", 100)
    tol_p, tol_deg = (1e-8, 1e-6) if tight else (2e-5, 3e-3)
    _, _, reg, res = framed
    model = reg.model
    rng = np.random.default_rng(5)
    frames = np.stack([box_frame(-0.2 + 0.04 * rng.uniform(-1, 1), 0.15, np.radians(170.0)), np.eye(4)])
    frames[1, :3, :3] = rot_z(np.radians(-40.0))
    frames[1, :3, 3] = [0.03, -0.05, 0.0]
    t = res.reference.t[::199]
    p, R, d, cov = model.predict(t, frames)
    m, S = model.local_chart(t)
    for k in range(len(t)):
        pp, Rp, dp, cp = plain_product(m[:, k], S[:, k], model.C, frames)
        np.testing.assert_allclose(p[k], pp, atol=tol_p)
        assert np.degrees(so3_angle(R[k].T @ Rp)) < tol_deg
        assert d[k] == pytest.approx(dp, abs=tol_p)
        np.testing.assert_allclose(cov[k], cp, rtol=1e-5, atol=(1e-6 if tight else 1e-4) * np.abs(cp).max())


def test_one_demonstration_in_one_frame_is_reproduced_moved():
    (tr,) = synthetic_trajectories(1, 1500, rng=4, pos_noise=0.0, rot_noise=0.0)
    F0 = box_frame(*BOX_NOMINAL)
    art = [
        TaskFrames(
            trial=tr.trial,
            names=["B0"],
            T=F0[None],
            T_W=F0[None],
            cov=np.eye(6)[None] * 1e-10,
            window=np.zeros((1, 2)),
            residual_rms=np.zeros(1),
        )
    ]
    # the new box: 40 mm away and turned by 180 deg, so the moved motion is ~180 deg from the
    # demonstrations' chart centre R_ref (where a chart at R_ref breaks down)
    F1 = box_frame(BOX_NOMINAL[0] + 0.03, BOX_NOMINAL[1] - 0.025, np.pi)
    reg = _tpgmm(art, {"B0": F1}, frames=["B0"], n_components=24)
    res = regress(reg, [tr], seed=0)
    ref = res.reference
    M = F1 @ se3_inv(F0)
    p_demo = np.stack([np.interp(ref.t, tr.t, tr.p_R_G[:, k]) for k in range(3)], 1)
    r_demo = so3_log(tr.R_R_G)
    R_demo = so3_exp(np.stack([np.interp(ref.t, tr.t, r_demo[:, k]) for k in range(3)], 1))
    p_moved = p_demo @ M[:3, :3].T + M[:3, 3]
    R_moved = M[:3, :3] @ R_demo
    e_p = 1e3 * np.linalg.norm(ref.p - p_moved, axis=1)
    e_r = np.degrees(so3_angle(np.swapaxes(ref.R, 1, 2) @ R_moved))
    assert np.sqrt(np.mean(e_p**2)) < 2.0 and e_p.max() < 8.0, (np.sqrt(np.mean(e_p**2)), e_p.max())
    assert np.sqrt(np.mean(e_r**2)) < 0.5 and e_r.max() < 2.0
    # exactly the same Gaussian as for the demonstrated frame, moved
    p0, R0, d0, c0 = reg.predict_pose(ref.t, F0[None])
    np.testing.assert_allclose(ref.p, p0 @ M[:3, :3].T + M[:3, 3], atol=1e-9)
    assert so3_angle(np.swapaxes(ref.R, 1, 2) @ M[:3, :3] @ R0).max() < 1e-8
    Ad = np.eye(7)
    Ad[:3, :3] = M[:3, :3]
    np.testing.assert_allclose(ref.cov, Ad @ c0 @ Ad.T, atol=1e-12)
    assert np.degrees(so3_angle(res.demos.R_ref.T @ R_moved)).max() > 179.0


def test_product_is_well_defined_at_180_degrees():
    """Two frames hold the same local Gaussian of a gripper pointing down; placed at yaw +179 and -179 deg
    their means are two rotations by ~180 deg (where log, and any chart at the identity, flips), and the
    product is their geodesic midpoint, yaw 180 deg, with half the covariance."""
    T = 5
    rng = np.random.default_rng(0)
    R_loc = rot_x(np.pi) @ so3_exp(0.05 * rng.standard_normal((T, 3)))
    p_loc = rng.uniform(-0.2, 0.2, (T, 3))
    cov = np.broadcast_to(np.diag([1e-6] * 3 + [1e-4] * 3 + [1e-6]), (2, T, 7, 7)).copy()
    local = FrameGaussians(np.stack([p_loc] * 2), np.stack([R_loc] * 2), np.full((2, T), 0.05), cov, np.linalg.inv(cov))
    F = np.tile(np.eye(4), (2, 1, 1))
    F[0, :3, :3], F[1, :3, :3] = rot_z(np.radians(179)), rot_z(np.radians(-179))
    p, R, d, c = product(move(local, F))
    want = rot_z(np.pi) @ R_loc
    assert np.degrees(so3_angle(np.swapaxes(R, 1, 2) @ want)).max() < 1e-6
    c179 = np.cos(np.radians(179))
    np.testing.assert_allclose(p, p_loc * [c179, c179, 1.0], atol=1e-12)  # the mean of the two
    np.testing.assert_allclose(d, 0.05)
    # two equal precisions: half the covariance (the rotation block up to the 2-deg disagreement)
    np.testing.assert_allclose(c[:, :3, :3] - 0.5e-6 * np.eye(3), 0.0, atol=1e-15)
    np.testing.assert_allclose(c[:, 3:6, 3:6] - 0.5e-4 * np.eye(3), 0.0, atol=1e-8)


def test_reference_follows_a_new_box_start(framed):
    trajs, frames, reg, res = framed
    gmr = regress(registry.build("regressor", {"name": "gmr", "figures": False}), trajs, seed=0).reference
    t = res.reference.t
    T = len(t)
    k_grasp, k_insert = int(0.3 * T), int(0.8 * T)  # the base motion grasps at phase 0.25-0.32, inserts at 0.8
    new = {"B0": box_frame(BOX_NOMINAL[0] + 0.04, BOX_NOMINAL[1] - 0.04, np.radians(25.0)), "R": np.eye(4)}
    ref = reg.reference_for(new, t, like=res.reference)
    # the grasp, seen from the box, is where the demonstrations grasped
    want = (new["B0"] @ se3_inv(box_frame(*BOX_NOMINAL)) @ np.r_[BOX_NOMINAL[0], BOX_NOMINAL[1], 0.025, 1.0])[:3]
    assert 1e3 * np.linalg.norm(ref.p[k_grasp] - want) < 4.0
    assert 1e3 * np.linalg.norm(gmr.p[k_grasp] - want) > 20.0  # the time-indexed mean goes where the boxes were
    yaw = np.degrees(np.arctan2(ref.R[k_grasp, 1, 0], ref.R[k_grasp, 0, 0]))
    yaw_nominal = np.degrees(np.arctan2(res.reference.R[k_grasp, 1, 0], res.reference.R[k_grasp, 0, 0]))
    assert abs((yaw - yaw_nominal) - 25.0) < 2.0
    # the insertion stays in {R}
    assert 1e3 * np.linalg.norm(ref.p[k_insert] - [0.0, 0.0, 0.025]) < 4.0
    assert ref.wrench_mean is res.reference.wrench_mean and ref.regressor == "tpgmm"
    # the stored model alone regenerates the same reference
    p, R, d, cov = regenerate(res.gmm, new, t)
    np.testing.assert_allclose(p, ref.p, atol=1e-12)
    np.testing.assert_allclose(cov, ref.cov, atol=1e-15)
    # the stage's reference is for the task's own frames
    q = nominal_frames(TaskConfig())
    np.testing.assert_allclose(res.gmm["query_frames"][0], q["B0"])
    np.testing.assert_allclose(res.reference.p, reg.reference_for(q, t).p, atol=1e-12)
    assert res.summary["frames"] == ["B0", "R"] and res.summary["converged"]
    # each trial, reproduced for its own frames, is close; the task's own frames are not any trial's
    own = res.summary["rmse_vs_demos_own_frames"]
    assert own["pos_mm"] < 5.0 and own["rot_deg"] < 1.0, own
    assert res.summary["rmse_vs_demos"]["pos_mm"] > 3 * own["pos_mm"]


def test_trials_without_a_box_frame_are_refused_in_one_line():
    trajs, frames = framed_trajectories(2, 400, rng=1)
    only_R = [
        dataclasses.replace(
            f,
            names=["R"],
            T=f.T[1:],
            T_W=f.T_W[1:],
            cov=f.cov[1:],
            window=f.window[1:],
            residual_rms=f.residual_rms[1:],
        )
        for f in frames
    ]
    with pytest.raises(
        ConfigError,
        match=r"config error: regressor.frames: B0 not among trial trial00's task frames \(R\).*markers=box",
    ):
        regress(_tpgmm(only_R), trajs)
    with pytest.raises(InputError, match="no task frames"):
        regress(_tpgmm(None), trajs)
    with pytest.raises(InputError, match="trial trial01 has no task frames"):
        regress(_tpgmm(frames[:1]), trajs)
