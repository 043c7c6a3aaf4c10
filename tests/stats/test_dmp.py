"""Discrete DMPs and the quaternion DMP: reproduction, goal convergence and generalisation, the
closed-form rollout against per-step integration, the covariance, and ``regressor=dmp`` end to end."""

import json
import subprocess
from pathlib import Path

import numpy as np
import pytest
import yaml

import lfd.stats.primitive_regressors  # noqa: F401  (registers dmp)
from lfd import registry
from lfd.errors import InputError
from lfd.geometry import is_rotation, rot_x, rot_z, so3_angle, so3_exp, so3_right_jacobian
from lfd.stats.dataset import build_demos
from lfd.stats.dmp import DMP, PoseDMP, QuaternionDMP, phase_basis
from lfd.stats.reference import regress
from lfd.testing.stats import R_DOWN, synthetic_trajectories

CONF = Path(__file__).resolve().parents[2] / "conf" / "regressor"


def _min_jerk(t, t0, t1, a, b):
    u = np.clip((t - t0) / (t1 - t0), 0, 1)[:, None]
    return a + (b - a) * (10 * u**3 - 15 * u**4 + 6 * u**5)


def _demo(t, goal=(0.3, -0.1, 0.05)):
    """A smooth reach starting and ending at rest: two minimum-jerk segments with a via point."""
    a, v, b = np.array([0.0, 0.1, 0.2]), np.array([0.15, 0.2, 0.25]), np.array(goal)
    t1 = 0.45 * t[-1]
    return np.where((t < t1)[:, None], _min_jerk(t, 0, t1, a, v), _min_jerk(t, t1, t[-1], v, b))


# ------------------------------------------------------------------------------------------------
def _rk4_rollout(m: DMP, t_end, dt, y0, g, w):
    """The DMP's ODEs integrated step by step (classical Runge-Kutta), the forcing evaluated anew each stage."""

    def rhs(t, s):
        y, z = s
        f = np.exp(-m.alpha_x * t / m.tau_) * (phase_basis(np.array([t / m.tau_]), m.n_basis, m.width)[0] @ w)
        return np.stack([z, m.alpha_z * (m.beta_z * (g - y) - z) + f]) / m.tau_

    s = np.stack([np.array(y0, float), np.zeros(len(y0))])
    out, ts = [], np.arange(0.0, t_end + dt / 2, dt)
    for t in ts:
        out.append(s[0].copy())
        k1 = rhs(t, s)
        k2 = rhs(t + dt / 2, s + dt / 2 * k1)
        k3 = rhs(t + dt / 2, s + dt / 2 * k2)
        k4 = rhs(t + dt, s + dt * k3)
        s = s + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    return ts, np.array(out)


def test_closed_form_rollout_matches_per_step_integration():
    t = np.linspace(0, 4.0, 801)
    m = DMP(n_basis=20).fit([t], [_demo(t)])
    rng = np.random.default_rng(0)
    w = m.w_ + 20 * rng.standard_normal(m.w_.shape)  # any weights: the rollout is the ODE's solution
    g = m.g_ + 0.1
    ts, ref = _rk4_rollout(m, 6.0, 2e-3, m.y0_, g, w)
    got = m.rollout(ts, goal=g, weights=w)
    # what is left: linear interpolation between the rollout's grid times (tau / steps = 1.6 ms apart)
    assert np.abs(got - ref).max() < 2e-6 * np.abs(ref).max()
    assert np.abs(ref - ref[0]).max() > 0.05  # it did move


def _qmul(a, b):
    w1, v1, w2, v2 = a[0], a[1:], b[0], b[1:]
    return np.r_[w1 * w2 - v1 @ v2, w1 * v2 + w2 * v1 + np.cross(v1, v2)]


def _qconj(q):
    return q * np.array([1, -1, -1, -1])


def _qexp(v):  # exp of the pure quaternion (0, v)
    n = np.linalg.norm(v)
    return np.r_[np.cos(n), np.sin(n) * v / n] if n > 1e-15 else np.r_[1.0, v]


def _qlog(q):  # vector part of log(q), q unit with w >= 0
    q = q if q[0] >= 0 else -q
    n = np.linalg.norm(q[1:])
    return np.arctan2(n, q[0]) * q[1:] / n if n > 1e-15 else q[1:].copy()


def _quat(R):
    from lfd.geometry import matrix_to_quat

    return matrix_to_quat(R, "wxyz")


def test_quaternion_dmp_matches_per_step_quaternion_integration():
    """State (q, z): e = 2 log(g * conj(q)) from the current quaternion, tau dz = alpha (beta (0 - e) - z) + f,
    de/dt = z / tau, angular velocity omega = -J_r(e) de/dt, q <- exp(omega dt / 2) * q."""
    T, N = 5.0, 1001
    t = np.linspace(0, T, N)
    s = _min_jerk(t, 0, T, np.zeros(1), np.ones(1))[:, 0]
    R = R_DOWN @ so3_exp(np.stack([0.4 * np.sin(np.pi * s), -0.3 * s, 1.2 * s], 1))  # pointing down, 70 deg turn
    m = QuaternionDMP(n_basis=25).fit([t], [R])
    d = m.dmp
    q, z = _quat(m.R0_), np.zeros(3)
    g = _quat(m.G_)
    dt, ts = 1e-3, np.arange(0, 1.5 * T, 1e-3)
    forcing = np.exp(-d.alpha_x * ts / d.tau_)[:, None] * (phase_basis(ts / d.tau_, d.n_basis, d.width) @ d.w_)
    out = []
    for f in forcing:
        out.append(q.copy())
        e = 2 * _qlog(_qmul(g, _qconj(q)))
        z = z + dt / d.tau_ * (d.alpha_z * (d.beta_z * (0 - e) - z) + f)
        omega = -so3_right_jacobian(e) @ (z / d.tau_)
        q = _qmul(_qexp(omega * dt / 2), q)
        q /= np.linalg.norm(q)
    idx = np.arange(0, len(ts), 50)
    from lfd.geometry import quat_to_matrix

    got = m.rollout(ts[idx])
    ang = np.rad2deg(so3_angle(np.swapaxes(got, 1, 2) @ quat_to_matrix(np.array(out)[idx])))
    assert ang.max() < 0.02
    assert np.rad2deg(so3_angle(m.R0_.T @ m.G_)) > 60  # a real rotation
    # and the model reproduces the demonstration it came from
    err = np.rad2deg(so3_angle(np.swapaxes(m.rollout(t), 1, 2) @ R))
    assert err.max() < 0.5
    np.testing.assert_allclose(quat_to_matrix(m.rollout_quat(t, "xyzw"), "xyzw"), m.rollout(t), atol=1e-12)
    # fitted from quaternions (scalar last) instead of matrices: the same model
    m2 = QuaternionDMP(n_basis=25).fit([t], [_quat(R)[:, [1, 2, 3, 0]]], order="xyzw")
    np.testing.assert_allclose(m2.rollout(t), m.rollout(t), atol=1e-9)


# ------------------------------------------------------------------------------------------------
def test_single_synthetic_demonstration_is_reproduced_pointing_down():
    tr = synthetic_trajectories(1, 2500, duration=25.0, rng=4, pos_noise=0.0, rot_noise=0.0, wrench=False)
    demos = build_demos(tr)
    t, y, R_true = demos.t[0], demos.y[0], tr[0].R_R_G
    assert np.rad2deg(so3_angle(R_DOWN.T @ R_true)).max() < 25 and np.rad2deg(so3_angle(R_true)).min() > 150
    pos = {}
    for nb in (50, 100):
        m = PoseDMP(n_basis=nb, observation_noise=False).fit(demos.t, demos.y, demos.R_ref, demos.duration)
        mean, cov = m.predict(t)
        e_p = 1e3 * np.linalg.norm(mean[:, :3] - y[:, :3], axis=1)
        rot = np.rad2deg(so3_angle(np.swapaxes(demos.R_ref @ so3_exp(mean[:, 3:6]), 1, 2) @ R_true))
        e_d = 1e3 * (mean[:, 6] - y[:, 6])
        pos[nb] = np.sqrt(np.mean(e_p**2))
        assert pos[nb] < 1.0 and e_p.max() < 2.0, (nb, pos[nb], e_p.max())
        assert np.sqrt(np.mean(rot**2)) < 0.5 and rot.max() < 1.0
        assert np.sqrt(np.mean(e_d**2)) < 1.0 and np.abs(e_d).max() < 2.0
        assert np.abs(cov).max() == 0.0  # one demonstration: no spread
    assert pos[100] < 0.5 * pos[50]  # finer basis, closer fit


def test_goal_convergence_and_a_new_goal():
    t = np.linspace(0, 3.0, 601)
    y = _demo(t)
    m = DMP().fit([t], [y])
    late = np.array([3.0, 9.0])
    np.testing.assert_allclose(m.rollout(late)[1], y[-1], atol=1e-6)  # converges to the goal
    assert np.abs(m.rollout(late)[0] - y[-1]).max() < 1e-3  # and is there at the end of the movement
    new = np.array([0.1, 0.3, -0.2])
    r = m.rollout(np.r_[t, 9.0], goal=new)
    np.testing.assert_allclose(r[-1], new, atol=1e-6)
    assert np.abs(r[-2] - new).max() < 2e-3
    np.testing.assert_allclose(r[0], y[0], atol=1e-12)  # same start
    # the shape is kept: the deviation from the old rollout grows smoothly towards the goal shift
    assert np.abs(r[300] - m.rollout(t[300:301])[0]).max() < np.abs(new - y[-1]).max()
    # orientation: a new goal rotation is reached exactly
    R = rot_z(0.8 * _min_jerk(t, 0, 3, np.zeros(1), np.ones(1))[:, 0]) @ R_DOWN
    q = QuaternionDMP().fit([t], [R])
    G_new = rot_x(0.5) @ R_DOWN
    Rr = q.rollout(np.array([0.0, 3.0, 9.0]), goal=G_new)
    assert np.all(is_rotation(Rr, 1e-9))
    assert np.rad2deg(so3_angle(Rr[2].T @ G_new)) < 1e-4
    assert np.rad2deg(so3_angle(Rr[1].T @ G_new)) < 0.2
    assert np.rad2deg(so3_angle(Rr[0].T @ R[0])) < 1e-9


def test_goal_scaling_generalises_and_refuses_a_zero_amplitude():
    t = np.linspace(0, 2.0, 401)
    y = np.concatenate([_demo(t)[:, :1], np.zeros((len(t), 1))], 1)
    with pytest.raises(InputError, match="scaling=goal.*dimension 1"):
        DMP(scaling="goal").fit([t], [y])
    m = DMP(scaling="goal").fit([t], [y[:, :1]])
    # twice the amplitude: the whole movement is the demonstration scaled about the start
    r = m.rollout(t, goal=y[0, :1] + 2 * (y[-1, :1] - y[0, :1]))
    np.testing.assert_allclose(r - y[0, 0], 2 * (m.rollout(t) - y[0, 0]), atol=1e-9)


def test_covariance_is_zero_for_identical_demos_and_grows_with_their_spread():
    t = np.linspace(0, 4.0, 801)
    base = _demo(t)
    same = DMP().fit([t] * 3, [base] * 3)
    assert np.abs(same.predict(t)[1]).max() < 1e-20
    offsets = np.array([-0.02, 0.0, 0.01, 0.03])
    covs = []
    for k in (1.0, 2.0):
        ys = [base + k * c * np.array([1.0, 2.0, 0.0]) for c in offsets]
        mean, cov = DMP().fit([t] * 4, ys).predict(t)
        np.testing.assert_allclose(mean, base + k * offsets.mean() * np.array([1.0, 2.0, 0.0]), atol=1e-4)
        covs.append(cov)
    v = np.var(offsets, ddof=1)
    np.testing.assert_allclose(covs[0][:, 0, 0], v, rtol=0.02)  # the demonstrations' own spread
    np.testing.assert_allclose(covs[0][:, 0, 1], 2 * v, rtol=0.02)  # correlated dimensions
    np.testing.assert_allclose(covs[0][:, 1, 1], 4 * v, rtol=0.02)
    assert np.abs(covs[0][:, 2]).max() < 1e-12
    np.testing.assert_allclose(covs[1], 4 * covs[0], rtol=1e-6, atol=1e-15)  # twice the spread, 4x the variance


# ------------------------------------------------------------------------------------------------
def test_registered_dmp_gives_a_well_formed_reference(trials):
    res = regress(registry.build("regressor", {"name": "dmp"}), trials, seed=0)
    ref = res.reference
    T = len(ref.t)
    assert T == 2501 and ref.regressor == "dmp"
    assert ref.p.shape == (T, 3) and ref.cov.shape == (T, 7, 7) and np.all(is_rotation(ref.R, 1e-9))
    assert np.rad2deg(so3_angle(R_DOWN.T @ ref.R).max()) < 25
    assert np.linalg.eigvalsh(ref.cov).min() > -1e-15
    m = res.summary["rmse_vs_timewise_mean"]
    assert m["pos_mm"] < 1.5 and m["rot_deg"] < 0.4 and m["finger_mm"] < 1.0, m
    # the spread of the reference is the trials' spread (baseline: the time-wise covariance)
    base = regress(registry.build("regressor", {"name": "baseline"}), trials, seed=0).summary["sigma_mean"]
    sig = res.summary["sigma_mean"]
    for k in ("pos_mm", "rot_deg"):
        assert 0.7 * base[k] < sig[k] < 1.3 * base[k], (k, sig[k], base[k])
    # the finger: the trials differ by noise only; the residuals about the smooth rollouts (noise and
    # the fast closing the basis does not follow) are the spread, unless left out
    assert base["finger_mm"] < sig["finger_mm"] < 1.0
    smooth = regress(registry.build("regressor", {"name": "dmp", "observation_noise": False}), trials, seed=0)
    assert smooth.summary["sigma_mean"]["finger_mm"] < 0.5 * base["finger_mm"]  # the trials differ by noise only
    g = res.gmm
    assert g["weights_pd"].shape == (4, 50, 4) and g["weights_rot"].shape == (4, 50, 3)
    assert float(g["tau"]) == pytest.approx(25.0, abs=0.05)


def test_dmp_through_the_regressor_stage(tmp_path, trials):
    from lfd.artefacts import ArtefactStore
    from lfd.stages.regressor import run_regressor
    from lfd.types import Reference
    from tests.helpers import stage_context

    section = {"name": "dmp", "figures": False}  # the option regressor=dmp: the model's defaults
    ctx = stage_context(tmp_path, regressor=registry.validate_section("regressor", section))
    res = run_regressor(ctx, {"filter": {"trajectories": trials}})
    ref = res.artefacts["reference"]
    assert isinstance(ref, Reference) and ref.regressor == "dmp" and res.summary["name"] == "dmp"
    store = ArtefactStore(tmp_path)
    store.save("regressor", res.artefacts, config=section, config_hash="x", summary=res.summary, figures=[])
    back = store.load("regressor")
    np.testing.assert_array_equal(back["reference"].cov, ref.cov)
    np.testing.assert_array_equal(back["gmm"]["weights_rot"], res.artefacts["gmm"]["weights_rot"])
    json.dumps(res.summary)


def test_dmp_options_are_checked():
    from lfd.errors import ConfigError

    for bad in ({"n_basis": 1}, {"n_basis": 5000}, {"x_end": 1.0}, {"steps": 10**7}, {"scaling": "amp"}):
        with pytest.raises(ConfigError, match=next(iter(bad))):
            registry.validate_section("regressor", {"name": "dmp", **bad})


def test_regressors_experiment_sweeps_dmp():
    exp = yaml.safe_load((CONF.parent / "experiment" / "regressors.yaml").read_text())
    assert "dmp" in exp["hydra"]["sweeper"]["params"]["regressor"].split(",")


@pytest.mark.slow
def test_cli_regressor_dmp_writes_a_reference(tmp_path, lfd_cli):
    from lfd.artefacts import ArtefactStore

    run = tmp_path / "run"
    args = [
        "regressor=dmp",
        "stages=[demos,filter,regressor]",
        "demos.n_trials=2",
        "demos.duration=10",
        "demos.render=false",
        "demos.plot=false",
        "filter.figures=false",
        "regressor.figures=false",
        "progress=false",
        f"run_dir={run}",
        f"cache_dir={tmp_path / 'cache'}",
    ]
    r = subprocess.run([lfd_cli, *args], cwd=tmp_path, capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stdout + r.stderr
    ref = ArtefactStore(run).load("regressor")["reference"]
    assert ref.regressor == "dmp" and len(ref.t) > 900 and np.all(np.isfinite(ref.cov))
    s = json.loads((run / "summary.json").read_text())["regressor"]
    assert s["name"] == "dmp" and s["rmse_vs_timewise_mean"]["pos_mm"] < 5


def test_a_turn_beyond_pi_is_reproduced():
    """270 deg about the vertical, pointing down: the error to the goal passes |e| = pi on the way."""
    t = np.linspace(0, 6.0, 1201)
    ang = np.deg2rad(270) * _min_jerk(t, 0, 6.0, np.zeros(1), np.ones(1))[:, 0]
    R = rot_z(ang) @ R_DOWN
    m = QuaternionDMP().fit([t], [R])
    err = np.rad2deg(so3_angle(np.swapaxes(m.rollout(t), 1, 2) @ R))
    assert err.max() < 0.5
    mid = m.rollout(t[600:601])[0]
    assert np.rad2deg(so3_angle(mid.T @ R[600])) < 0.5 and np.rad2deg(so3_angle(R[0].T @ R[600])) > 120
    # the start given explicitly (log(G R0^T) is -90 deg): it still turns the demonstrated way round
    np.testing.assert_allclose(m.rollout(t, R0=R[0]), m.rollout(t), atol=1e-9)


def test_trials_with_an_invalid_stretch(trials):
    gap = synthetic_trajectories(4, 600, duration=25.0, rng=1, invalid_gap=True)
    res = regress(registry.build("regressor", {"name": "dmp"}), gap, seed=0)
    assert np.all(np.isfinite(res.reference.cov)) and np.abs(res.reference.p).max() < 0.5  # the garbage is ignored
    assert res.summary["rmse_vs_timewise_mean"]["pos_mm"] < 1.5


def test_the_documented_notebook_example_runs():
    doc = (CONF.parents[1] / "docs" / "regressors.md").read_text()
    code = doc.split("```python\n", 1)[1].split("```", 1)[0]
    ns: dict = {}
    exec(compile(code, "docs/regressors.md", "exec"), ns)
    goal = np.array([0.2, 0.0, 1.5])
    np.testing.assert_allclose(ns["dmp"].rollout(np.array([60.0]), goal=goal)[0], goal, atol=1e-6)
    assert np.abs(ns["mean"] - ns["y"]).max() < 2e-3 and ns["cov"].shape == (501, 3, 3)
    assert np.rad2deg(so3_angle(ns["R"][-1].T @ rot_z(1.5) @ R_DOWN)) < 0.5


def test_ijspeert_forcing_fit_reproduces_too_but_is_noisier_on_mocap_like_data(trials):
    t = np.linspace(0, 3.0, 601)
    y = _demo(t)
    m = DMP(fit="forcing").fit([t], [y])
    assert 1e3 * np.sqrt(np.mean(np.sum((m.rollout(t) - y) ** 2, 1))) < 1.0
    np.testing.assert_allclose(m.rollout(np.array([9.0]))[0], y[-1], atol=1e-6)
    err = {
        f: regress(registry.build("regressor", {"name": "dmp", "fit": f}), trials).summary["rmse_vs_timewise_mean"]
        for f in ("trajectory", "forcing")
    }
    # second derivatives of noisy samples: the forcing fit follows the trials' mean less closely
    assert (
        err["trajectory"]["pos_mm"] < err["forcing"]["pos_mm"]
        and err["trajectory"]["rot_deg"] < err["forcing"]["rot_deg"]
    )


def test_bad_arrays_are_one_line_input_errors():
    t = np.linspace(0, 1, 50)
    with pytest.raises(InputError, match=r"trial 1: times \(50,\) and values \(49, 3\)"):
        DMP().fit([t, t], [np.zeros((50, 3)), np.zeros((49, 3))])
    with pytest.raises(InputError, match="trial 0: expected strictly increasing"):
        DMP().fit([t[::-1]], [np.zeros((50, 2))])
    with pytest.raises(InputError, match=r"trial 0: rotations \(50, 3\)"):
        QuaternionDMP().fit([t], [np.zeros((50, 3))])
    np.testing.assert_allclose(DMP().fit([t], [np.sin(t)]).rollout(t)[:, 0], np.sin(t), atol=2e-3)  # 1-D values
