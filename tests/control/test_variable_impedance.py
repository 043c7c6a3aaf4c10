"""variable_impedance on plain arrays: the stiffness follows the demonstrations' precision, bounded in
value and rate; the energy tank refuses what it cannot pay; the feedforward is the demonstrated wrench
at the tool point."""

import numpy as np
import pytest

from lfd import registry
from lfd.control.controllers import ControlReference, ControlState, with_robot_gains
from lfd.control.schedule import DemoSchedule, demo_schedule, dilate, erode
from lfd.errors import ConfigError
from lfd.kinematics.robot import load_robot

DT = 1e-3


def _build(section: dict):
    """The controller with the default robot's nominal gains where the section leaves them null."""
    return registry.build("controller", with_robot_gains(section, load_robot()))


def _reference(n, cov_E, wrench_S=None, T=None):
    T_S_E = np.tile(np.eye(4), (n, 1, 1)) if T is None else T
    return ControlReference(
        dt=DT,
        q_t=np.zeros((n, 7)),
        qd_t=np.zeros((n, 7)),
        T_S_E=T_S_E,
        demo=DemoSchedule(cov_E=cov_E, wrench_S=wrench_S),
    )


def _two_phases(n, precise_sd=0.2e-3, loose_sd=20e-3):
    """First half precise (sd 0.2 mm, 0.2 mrad), second half loose (20 mm, 20 mrad)."""
    sd = np.where(np.arange(n) < n // 2, precise_sd, loose_sd)
    return np.eye(6)[None] * (sd**2)[:, None, None]


def test_stiffness_follows_the_precision_within_its_bounds_and_rate():
    n = 2000
    c = _build({"name": "variable_impedance", "stiffness_rate": 2.0})
    c.reset(_reference(n, _two_phases(n)))
    p = c.params
    k = c.k_E[:, 0]
    assert k[: n // 2 - 600].min() > 0.95 * p.pos_stiffness_max  # stiff where the demonstrations agree
    assert k[n // 2 + 600 :].max() < 1.1 * p.pos_stiffness_min  # compliant where they vary
    assert k.min() >= p.pos_stiffness_min and k.max() <= p.pos_stiffness_max
    # |dK/dt| <= 2 x range per second, and the fall comes after the precise phase (a dilation)
    assert np.abs(np.diff(k)).max() <= 2.0 * (p.pos_stiffness_max - p.pos_stiffness_min) * DT * (1 + 1e-9)
    assert k[n // 2 + 100] > 0.5 * (p.pos_stiffness_max + p.pos_stiffness_min)
    # the rotation block too, and K in {S} is the tool-frame schedule rotated by the reference tool
    assert c.k_E[0, 3] > 0.95 * p.rot_stiffness_max  # half way where the spread is rot_sigma (20 mrad)
    assert c.k_E[-1, 3] == pytest.approx(0.5 * (p.rot_stiffness_min + p.rot_stiffness_max))
    np.testing.assert_allclose(np.diagonal(c.K_S[0]), c.k_E[0])
    # damping from the damping ratio: D = 2 zeta sqrt(K m)
    np.testing.assert_allclose(c.D_S[0, 0, 0], 2 * p.damping_ratio * np.sqrt(c.k_E[0, 0] * p.apparent_mass))


def test_tool_frame_axes_get_their_own_stiffness():
    # loose along the tool's x only (sd 32 mm), the tool turned 90 deg about z in {S}: {S}'s y axis is the soft one
    n = 10
    cov = np.tile(np.diag([1e-3, 1e-8, 1e-8, 1e-8, 1e-8, 1e-8]), (n, 1, 1))
    T = np.tile(np.eye(4), (n, 1, 1))
    T[:, :3, :3] = [[0, -1, 0], [1, 0, 0], [0, 0, 1]]
    c = _build({"name": "variable_impedance"})
    c.reset(_reference(n, cov, T=T))
    K = c.K_S[0, :3, :3]
    assert K[1, 1] < 1.2 * c.params.pos_stiffness_min and K[2, 2] > 0.9 * c.params.pos_stiffness_max


def _state(e_x):
    """The tool at -e_x along x of its target (at the origin), at rest; J = [I | 0]."""
    J = np.zeros((6, 7))
    J[:, :6] = np.eye(6)
    T = np.eye(4)
    T[0, 3] = -e_x
    return ControlState(7, tool=lambda: (T, J))


def test_tank_refuses_a_stiffness_increase_it_cannot_pay():
    n = 4
    cov = np.tile(np.eye(6) * 1.0, (n, 1, 1))  # loose: K_min
    cov[2:] = np.eye(6) * 1e-12  # then precise: K_max (rate bound wide open)
    ref = _reference(n, cov)
    e = 0.02  # 20 mm off: raising K_x by 800 N/m stores 0.5 * 800 * 0.02^2 = 0.16 J in the spring
    params = {
        "name": "variable_impedance",
        "stiffness_rate": 1e6,
        "tank_initial": 0.1,
        "tank_max": 2.0,
        "tank_min": 0.01,
    }
    c = _build(params)
    c.reset(ref)
    s = _state(e)
    c(1, s)
    K_before = c.K.copy()
    tau = c(2, s)
    assert c.refused == 1 and np.array_equal(c.K, K_before)  # refused: the stiffness stays
    assert c.tank >= c.params.tank_min and c.tank_low >= c.params.tank_min
    np.testing.assert_allclose(tau[0], c.params.pos_stiffness_min * e, rtol=1e-3)
    # a tank that can pay lets it through, and is charged what the spring gained
    c = _build({**params, "tank_initial": 1.0})
    c.reset(ref)
    c(1, s)
    c(2, s)
    dV = 0.5 * (c.k_E[2, 0] - c.k_E[1, 0]) * e**2
    assert c.refused == 0 and c.K[0, 0] == pytest.approx(c.params.pos_stiffness_max)
    assert c.tank == pytest.approx(1.0 - dV, rel=1e-6) and c.record()["tank_paid_J"] == pytest.approx(dV, rel=1e-6)


def test_damping_refills_the_tank_up_to_its_capacity():
    n = 3
    c = _build({"name": "variable_impedance", "tank_initial": 0.5, "tank_max": 0.6})
    c.reset(_reference(n, np.tile(np.eye(6) * 1e-12, (n, 1, 1))))
    s = _state(0.0)
    s.qd[:6] = [0.5, 0, 0, 0, 0, 0]  # the tool moving at 0.5 m/s: the damper dissipates D v^2
    c(0, s)
    D = c.D_S[0, 0, 0]
    assert c.tank == pytest.approx(min(0.6, 0.5 + DT * D * 0.25))
    for k in range(2):
        for _ in range(500):
            c(k, s)
    assert c.tank == pytest.approx(0.6)


def test_feedforward_is_the_demonstrated_wrench_at_the_tool_point_in_its_window():
    # the demonstrations press 3 N down on {R} at the tool point p = (0.1, 0, 0) for 1 s in the middle
    t = np.arange(3000) * DT
    w_t = np.arange(0, 3.0, 0.01)
    F = np.where((w_t > 1.0) & (w_t < 2.0), -3.0, 0.0)
    p = np.array([0.1, 0.0, 0.0])
    mean = np.zeros((len(w_t), 6))
    mean[:, 2] = F
    mean[:, 3:] = np.cross(p, mean[:, :3])  # about {R}'s origin
    T_S_E = np.tile(np.eye(4), (len(t), 1, 1))
    T_S_E[:, :3, 3] = p
    pose = {"t": w_t, "R": np.tile(np.eye(3), (len(w_t), 1, 1)), "cov": np.tile(np.eye(7) * 1e-8, (len(w_t), 1, 1))}
    demo = demo_schedule(t, pose, {"t": w_t, "mean": mean}, T_S_E, np.eye(4))
    np.testing.assert_allclose(demo.wrench_S[1500], [0, 0, -3.0, 0, 0, 0], atol=1e-12)  # no moment at the tool
    ref = ControlReference(dt=DT, q_t=np.zeros((len(t), 7)), qd_t=np.zeros((len(t), 7)), T_S_E=T_S_E, demo=demo)
    c = _build({"name": "variable_impedance", "feedforward": True, "feedforward_gain": 0.5})
    c.reset(ref)
    assert c.gate[500] == 0 and c.gate[1500] == 1 and c.gate[2500] == 0
    assert 0 < c.gate[1050] < 1  # ramped in after the contact begins
    np.testing.assert_allclose(c.w_ff[1500, 2], -1.5)
    # along the pressing direction the stiffness eases to K_min, across it stays
    np.testing.assert_allclose(c.K_S[1500, 2, 2], c.params.pos_stiffness_min, rtol=1e-9)
    assert c.K_S[1500, 0, 0] > 0.9 * c.params.pos_stiffness_max
    off = _build({"name": "variable_impedance"})
    off.reset(ref)
    assert not off.w_ff.any()


def test_rate_bounds():
    x = np.array([0.0, 0, 1, 1, 0, 0])
    np.testing.assert_allclose(dilate(x, 0.5), [0, 0.5, 1, 1, 0.5, 0])
    np.testing.assert_allclose(erode(x, 0.5), [0, 0, 0.5, 0.5, 0, 0])


def test_params_checked():
    with pytest.raises(ConfigError, match="pos_stiffness_min"):
        _build({"name": "variable_impedance", "pos_stiffness_min": 5000.0})
    with pytest.raises(ConfigError, match="tank_initial"):
        _build({"name": "variable_impedance", "tank_initial": 5.0})
    with pytest.raises(ConfigError, match="feedforward_gain"):
        _build({"name": "variable_impedance", "feedforward_gain": 1.5})
    c = _build({"name": "variable_impedance"})
    with pytest.raises(ValueError, match="demo"):
        c.reset(
            ControlReference(dt=DT, q_t=np.zeros((2, 7)), qd_t=np.zeros((2, 7)), T_S_E=np.tile(np.eye(4), (2, 1, 1)))
        )


def test_the_1khz_path_is_the_documented_law_to_the_bit():
    # the step is written in few numpy calls (ndarray.dot, y.dot(J), plain floats): it must give the bits of
    # tau = J^T (K e - D J qd + w_ff) + (I - J^T (J J^T + eps)^-1 J) tau_n + bias + payload written with @
    import math

    rng = np.random.default_rng(3)
    n = 40
    T_S_E = np.tile(np.eye(4), (n, 1, 1))
    for k in range(n):
        w = rng.normal(0, 0.3, 3)
        th = np.linalg.norm(w)
        W = np.array([[0, -w[2], w[1]], [w[2], 0, -w[0]], [-w[1], w[0], 0]]) / th
        T_S_E[k, :3, :3] = np.eye(3) + math.sin(th) * W + (1 - math.cos(th)) * W @ W
        T_S_E[k, :3, 3] = rng.normal(0, 0.3, 3)
    sd = np.linspace(0.1e-3, 20e-3, n)
    cov = np.eye(6)[None] * (sd**2)[:, None, None]
    wrench = np.zeros((n, 6))
    wrench[:, 2] = np.where(np.arange(n) > n // 3, -3.0, 0.0)
    ref = _reference(n, cov, wrench_S=wrench, T=T_S_E)
    ref.q_t[:] = rng.normal(0, 0.5, (n, 7))
    c = _build(
        {"name": "variable_impedance", "feedforward": True, "feedforward_ramp_s": 0.005}
        | {"tank_initial": 50.0, "tank_max": 100.0}  # a tank that pays every change: the schedule is in force
    )
    c.reset(ref)
    jac, T = np.zeros((6, 9)), np.eye(4)
    s = ControlState(7, tool=lambda: (T, jac[:, :7]))
    null, Y = c.null, None
    for k in range(n):
        jac[:] = rng.normal(0, 0.5, (6, 9))
        T[:3, :3], T[:3, 3] = T_S_E[k, :3, :3] @ _small_rotation(rng), T_S_E[k, :3, 3] + rng.normal(0, 0.01, 3)
        s.q[:], s.qd[:], s.bias[:], s.tau_payload[:] = rng.normal(0, 0.5, (4, 7))
        tau = c(k, s).copy()
        J = jac[:, :7]
        M = T_S_E[k, :3, :3] @ T[:3, :3].T
        vee = np.array([M[2, 1] - M[1, 2], M[0, 2] - M[2, 0], M[1, 0] - M[0, 1]])
        a = math.acos(max(-1.0, min(1.0, (M[0, 0] + M[1, 1] + M[2, 2] - 1.0) / 2.0)))
        e = np.concatenate([T_S_E[k, :3, 3] - T[:3, 3], (0.5 if a < 1e-6 else a / (2.0 * math.sin(a))) * vee])
        F = c.K_S[k] @ e - c.D_S[k] @ (J @ s.qd) + c.w_ff[k]
        tau_n = null.Kn * (ref.q_t[k] - s.q) - null.Dn * s.qd
        if k % null.every == 0:  # (J J^T)^-1 refreshed every `every` steps
            Y = np.linalg.inv(J @ J.T + 1e-6 * np.eye(6))
        want = J.T @ F + (tau_n - J.T @ (Y @ (J @ tau_n))) + s.bias + s.tau_payload
        assert np.array_equal(tau, want), (k, np.abs(tau - want).max())
    assert c.refused == 0 and c.gate.max() == 1.0  # every step's schedule in force, the feedforward acting


def _small_rotation(rng):
    w = rng.normal(0, 0.02, 3)
    W = np.array([[0, -w[2], w[1]], [w[2], 0, -w[0]], [-w[1], w[0], 0]])
    return np.eye(3) + W + 0.5 * W @ W  # near a rotation: the log's formula only needs R_t R^T's entries
