"""lfd-export on a run built with the artefact store, read back with rosbags and numpy."""

from __future__ import annotations

import json
import subprocess
import sys
import time
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pytest
import yaml
from rosbags.highlevel import AnyReader
from rosbags.typesys import Stores, get_typestore

from lfd.artefacts import ArtefactStore
from lfd.export.plan import gripper_position
from lfd.kinematics.robot import load_robot
from lfd.kinematics.robots.gen3 import ASSET
from lfd.types import Calibration, Placement

T = 40
STIFFNESS = [310.0, 320.0, 330.0, 340.0, 110.0, 120.0, 130.0]
DAMPING = [21.0, 22.0, 23.0, 24.0, 5.0, 6.0, 7.0]


def urdf_joint_names(urdf) -> list[str]:
    """The movable joints of a URDF in file order, read from the file itself (independent of lfd's model)."""
    return [
        j.get("name")
        for j in ET.parse(urdf).getroot().iter("joint")
        if j.get("type") in ("revolute", "continuous", "prismatic")
    ]


def placement(feasible=True, speed=1.0) -> Placement:
    t = np.linspace(2.0, 5.9, T)
    q = np.stack([0.3 * np.sin(speed * t + j) + 0.1 * j for j in range(7)], 1)
    T_R_S = np.eye(4)
    T_R_S[:3, 3] = (0.1, 0.6, -0.05)
    return Placement(
        bases=np.zeros((1, 3)),
        score=np.ones(1),
        feasible=np.array([feasible]),
        best=np.zeros(3),
        T_R_S=T_R_S,
        t=t,
        q=q,
        qd=np.gradient(q, t, axis=0),
        d=np.linspace(0.085, 0.04, T),
        manipulability=np.ones(T),
        err_pos=np.zeros(T),
        err_rot=np.zeros(T),
    )


def make_run(
    root: Path, *, with_placement=True, with_calibration=True, controller="joint_impedance", feasible=True, speed=1.0
) -> Path:
    store = ArtefactStore(root)
    if with_placement:
        store.save(
            "placement", {"placement": placement(feasible, speed)}, config={"robot": {"urdf": ""}}, config_hash="p1"
        )
    else:
        store.save("demos", {}, config={}, config_hash="d1")
    if with_calibration:
        cal = Calibration(
            dq=np.array([0.01, -0.02, 0.03, -0.04, 0.05, -0.06, 0.07]), T_R_S=placement().T_R_S, method="x"
        )
        store.save("calibration", {"calibration": cal}, config={}, config_hash="c1")
    ctrl = {"name": controller, "stiffness": STIFFNESS, "damping": DAMPING}
    store.save("replay", {}, config={"controller": ctrl}, config_hash="r1")
    return root


@pytest.fixture(scope="module")
def run(tmp_path_factory) -> Path:
    return make_run(tmp_path_factory.mktemp("run"))


def export(*args):
    return subprocess.run(
        [sys.executable, "-m", "lfd.export", *map(str, args)], capture_output=True, text=True, timeout=120
    )


def _plan_rows(t_all, p, lead_in):
    """Indices of the run's own samples inside the exported motion (after the lead-in)."""
    k = np.searchsorted(t_all, lead_in - 1e-9)
    return slice(k, k + len(p.t))


def test_mcap_bag_reads_back_with_rosbags(run, tmp_path):
    out = tmp_path / "plan"
    start_q = [0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7]
    before = time.time_ns()
    r = export(run, "--format", "mcap", "--out", out, "--lead-in-s", "3", "--start-q", ",".join(map(str, start_q)))
    after = time.time_ns()
    assert r.returncode == 0, r.stderr
    p = placement()
    dq = np.array([0.01, -0.02, 0.03, -0.04, 0.05, -0.06, 0.07])
    msgs, stamps = {}, {}
    with AnyReader([out], default_typestore=get_typestore(Stores.ROS2_HUMBLE)) as rd:
        assert next(iter(out.glob("*.mcap")), None) is not None
        for c, stamp, raw in rd.messages():
            msgs.setdefault(c.topic, []).append(rd.deserialize(raw, c.msgtype))
            stamps.setdefault(c.topic, []).append(stamp)
    jt = msgs["/lfd/joint_trajectory"][0]
    assert jt.__msgtype__ == "trajectory_msgs/msg/JointTrajectory"
    assert list(jt.joint_names) == urdf_joint_names(ASSET) == [f"joint_{i}" for i in range(1, 8)]
    tfs = np.array([pt.time_from_start.sec + pt.time_from_start.nanosec * 1e-9 for pt in jt.points])
    q = np.stack([pt.positions for pt in jt.points])
    qd = np.stack([pt.velocities for pt in jt.points])
    # at rest at both ends, from the given posture; the run's own samples unchanged after the lead-in
    assert tfs[0] == 0 and np.all(np.diff(tfs) > 0)
    np.testing.assert_allclose(q[0], start_q, atol=1e-12)
    np.testing.assert_allclose(qd[0], 0, atol=1e-12)
    np.testing.assert_allclose(qd[-1], 0, atol=1e-12)
    rows = _plan_rows(tfs, p, 3.0)
    np.testing.assert_allclose(tfs[rows], p.t - p.t[0] + 3.0, atol=1e-9)
    np.testing.assert_array_equal(q[rows], p.q - dq)
    np.testing.assert_array_equal(qd[rows], p.qd)
    assert np.all(np.abs(qd) <= 1.2218 + 1e-9)
    # the gripper: control_msgs/msg/GripperCommand goals for ros2_kortex's action, knuckle angle in rad
    grip = msgs["/lfd/gripper_command"]
    assert grip[0].__msgtype__ == "control_msgs/msg/GripperCommand" and len(grip) >= 2
    pos = np.array([g.position for g in grip])
    assert 0 <= pos.min() and pos.max() <= 0.81 and all(g.max_effort > 0 for g in grip)
    np.testing.assert_allclose(pos[-1], 0.81 * np.clip(1 - p.d[-1] / 0.085, 0, 1), atol=1e-12)
    # receive stamps are real times: the export's clock, the gripper goals along the trajectory
    t0 = stamps["/lfd/joint_trajectory"][0]
    assert before <= t0 <= after
    g_t = (np.array(stamps["/lfd/gripper_command"]) - t0) * 1e-9
    assert g_t[0] == 0 and np.all(np.diff(g_t) > 0) and g_t[-1] <= tfs[-1] + 1e-6
    g = msgs["/lfd/impedance_gains"][0]
    assert [d.label for d in g.layout.dim] == ["stiffness_damping", "joint"]
    np.testing.assert_array_equal(np.asarray(g.data).reshape(2, 7), [STIFFNESS, DAMPING])
    np.testing.assert_array_equal(msgs["/lfd/joint_offsets"][0].data, dq)


def test_bag_is_humble_format_and_reads_with_mcap_alone(run, tmp_path):
    """The version field is Humble's (5, which Jazzy also plays), its QoS numeric; the mcap file decodes
    with the mcap library's own ROS 2 decoder, from the schemas in the file (no rosbags typestore)."""
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory

    out = tmp_path / "plan"
    assert export(run, "--format", "mcap", "--out", out).returncode == 0
    info = yaml.safe_load((out / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert info["version"] == 5 and info["storage_identifier"] == "mcap"
    assert {"ros_distro", "type_description_hash"}.isdisjoint(str(info).split("'"))
    for tm in info["topics_with_message_count"]:
        qos = yaml.safe_load(tm["topic_metadata"]["offered_qos_profiles"])
        assert isinstance(qos, list) and all(
            isinstance(qos[0][k], int) for k in ("history", "reliability", "durability")
        )
    assert info["starting_time"]["nanoseconds_since_epoch"] > 1.6e18  # after 2020: a real time, not 0
    files = list(out.glob("*.mcap"))
    assert [f["path"] for f in info["files"]] == [files[0].name]
    seen = {}
    with open(files[0], "rb") as f:
        for schema, channel, message, decoded in make_reader(
            f, decoder_factories=[DecoderFactory()]
        ).iter_decoded_messages():
            seen.setdefault(channel.topic, (schema.name, message.log_time, decoded))
    assert seen["/lfd/joint_trajectory"][0] == "trajectory_msgs/msg/JointTrajectory"
    assert seen["/lfd/gripper_command"][0] == "control_msgs/msg/GripperCommand"
    jt = seen["/lfd/joint_trajectory"][2]
    assert len(jt.points[0].positions) == 7 and max(abs(v) for v in jt.points[-1].velocities) < 1e-12
    assert seen["/lfd/joint_trajectory"][1] == info["starting_time"]["nanoseconds_since_epoch"]


def test_a_lead_in_of_zero_and_a_plan_over_the_limits_are_refused_in_one_line(run, tmp_path):
    r = export(run, "--format", "csv", "--out", tmp_path / "a.csv", "--lead-in-s", "0")
    assert r.returncode == 2 and r.stderr.count("\n") == 1 and "--lead-in-s 0" in r.stderr and "> 0" in r.stderr
    fast = make_run(tmp_path / "fast", speed=8.0)  # q(t) eight times faster: joint velocities over 1.4 rad/s
    r = export(fast, "--format", "csv", "--out", tmp_path / "b.csv")
    assert (
        r.returncode == 2 and r.stderr.count("\n") == 1 and "robot's limit" in r.stderr and "--time-scale" in r.stderr
    )
    scale = float(r.stderr.split("--time-scale ")[1].split()[0])
    r = export(fast, "--format", "csv", "--out", tmp_path / "b.csv", "--time-scale", str(scale))
    assert r.returncode == 0, r.stderr  # the slow-down it names fits
    r = export(run, "--format", "csv", "--out", tmp_path / "c.csv", "--lead-in-s", "0.05", "--start-q", "1,1,1,1,1,1,1")
    assert r.returncode == 2 and r.stderr.count("\n") == 1 and "--lead-in-s" in r.stderr and "lead-in" in r.stderr
    assert not (tmp_path / "a.csv").exists() and not (tmp_path / "c.csv").exists()


def test_a_continuous_joint_is_reached_the_short_way(run, tmp_path):
    """joint_1 read as 2 pi + its first target (Kortex reports [0, 360) degrees): the lead-in does not unwind it."""
    from lfd.export.plan import load_plan

    q0 = placement().q[0] - np.array([0.01, -0.02, 0.03, -0.04, 0.05, -0.06, 0.07])
    start = q0 + np.array([2 * np.pi, 0, 0, 0, 0, 0, 0])
    plan = load_plan(run, 3.0, start)
    assert np.ptp(plan.q[plan.segment == 0, 0]) < 0.1 and plan.notes == []


def test_csv_columns_and_header(run, tmp_path):
    out = tmp_path / "plan.csv"
    r = export(run, "--format", "csv", "--out", out)
    assert r.returncode == 0, r.stderr
    lines = out.read_text().splitlines()
    meta = {ln[2:].split(": ", 1)[0]: json.loads(ln[2:].split(": ", 1)[1]) for ln in lines[1:] if ln.startswith("# ")}
    assert meta["stiffness"] == STIFFNESS and meta["damping"] == DAMPING
    h = next(i for i, ln in enumerate(lines) if not ln.startswith("#"))
    header = lines[h].split(",")
    assert header[:2] == ["t_s", "joint_1_rad"] and header[15] == "joint_1_rad_s2"
    assert header[-3:] == ["finger_distance_m", "gripper_position", "gripper_knuckle_rad"]
    data = np.loadtxt(out, delimiter=",", skiprows=h + 1, ndmin=2)
    p = placement()
    assert data.shape[1] == 25 and data[0, 0] == 0
    np.testing.assert_array_equal(data[[0, -1], 8:15], 0)  # at rest at both ends
    rows = _plan_rows(data[:, 0], p, 5.0)
    np.testing.assert_allclose(data[rows, 0], p.t - p.t[0] + 5.0, atol=1e-12)
    np.testing.assert_array_equal(data[rows, 1:8], p.q - np.array(meta["joint_offsets"]))
    np.testing.assert_array_equal(data[rows, 8:15], p.qd)
    np.testing.assert_array_equal(data[rows, 22], p.d)
    np.testing.assert_array_equal(data[rows, 23], gripper_position(p.d))
    np.testing.assert_allclose(data[rows, 24], 0.81 * gripper_position(p.d), atol=1e-15)


def test_run_without_placement_is_refused_in_one_line(tmp_path):
    run = make_run(tmp_path / "run", with_placement=False)
    r = export(run, "--format", "csv", "--out", tmp_path / "x.csv")
    assert r.returncode == 2 and r.stderr.count("\n") == 1 and str(run) in r.stderr and "placement" in r.stderr
    assert not (tmp_path / "x.csv").exists()
    run = make_run(tmp_path / "infeasible", feasible=False)
    r = export(run, "--format", "mcap", "--out", tmp_path / "x")
    assert r.returncode == 2 and r.stderr.count("\n") == 1 and "feasible" in r.stderr and not (tmp_path / "x").exists()


@pytest.mark.parametrize("fmt", ["csv", "mcap"])
def test_never_replaces_what_it_did_not_write(run, tmp_path, fmt):
    foreign = tmp_path / "mine"
    if fmt == "mcap":
        foreign.mkdir()
        (foreign / "metadata.yaml").write_text("rosbag2_bagfile_information: {}\n")
    else:
        foreign.write_text("my data\n")
    before = sorted((p.name, p.read_bytes()) for p in ([foreign] if foreign.is_file() else foreign.iterdir()))
    for extra in ([], ["--force"]):
        r = export(run, "--format", fmt, "--out", foreign, *extra)
        assert r.returncode == 2 and r.stderr.count("\n") == 1 and str(foreign) in r.stderr
    assert sorted((p.name, p.read_bytes()) for p in ([foreign] if foreign.is_file() else foreign.iterdir())) == before
    ours = tmp_path / "ours"
    assert export(run, "--format", fmt, "--out", ours).returncode == 0
    r = export(run, "--format", fmt, "--out", ours)
    assert r.returncode == 2 and "--force" in r.stderr
    assert export(run, "--format", fmt, "--out", ours, "--force").returncode == 0
    assert sorted(p.name for p in tmp_path.iterdir()) == ["mine", "ours"]  # no temporary left behind


def test_defaults_and_notes_without_calibration_or_joint_impedance(tmp_path):
    run = make_run(tmp_path / "run", with_calibration=False, controller="cartesian_impedance")
    out = tmp_path / "p.csv"
    r = export(run, "--format", "csv", "--out", out)
    assert r.returncode == 0, r.stderr
    assert "joint offsets 0" in r.stderr and "'cartesian_impedance'" in r.stderr
    meta = {
        ln[2:].split(": ", 1)[0]: json.loads(ln[2:].split(": ", 1)[1])
        for ln in out.read_text().splitlines()[1:]
        if ln.startswith("# ")
    }
    assert meta["joint_offsets"] == [0.0] * 7 and meta["stiffness"] == load_robot().stiffness.tolist()


def test_the_stage_configs_it_reads_are_recorded_in_the_manifests():
    """The export takes the URDF from the placement's config and the gains from the replay's."""
    from lfd.stages import SPECS

    reads = {s.name: s.reads for s in SPECS}
    assert "robot" in reads["placement"] and "controller" in reads["replay"]


def test_pyproject_declares_the_command_and_rosbags():
    import importlib
    import tomllib

    proj = tomllib.loads((Path(__file__).resolve().parents[2] / "pyproject.toml").read_text())["project"]
    mod, func = proj["scripts"]["lfd-export"].split(":")
    assert callable(getattr(importlib.import_module(mod), func))
    assert any(d.startswith("rosbags>=") and "<" in d for d in proj["dependencies"])


def test_resampled_to_1khz_for_low_level_servoing(run, tmp_path):
    out = tmp_path / "p.csv"
    r = export(run, "--format", "csv", "--out", out, "--rate", "1000", "--lead-in-s", "2", "--lead-out-s", "0.5")
    assert r.returncode == 0, r.stderr
    lines = out.read_text().splitlines()
    h = next(i for i, ln in enumerate(lines) if not ln.startswith("#"))
    data = np.loadtxt(out, delimiter=",", skiprows=h + 1, ndmin=2)
    p = placement()
    dq = np.array([0.01, -0.02, 0.03, -0.04, 0.05, -0.06, 0.07])
    assert len(data) == 6401  # 2 s + 3.9 s + 0.5 s at 1 kHz, both ends included
    np.testing.assert_allclose(np.diff(data[:, 0]), 1e-3, atol=1e-12)
    t = p.t - p.t[0] + 2.0
    inside = (data[:, 0] >= t[0]) & (data[:, 0] <= t[-1])
    for j in range(7):
        np.testing.assert_allclose(data[inside, 1 + j], np.interp(data[inside, 0], t, p.q[:, j] - dq[j]), atol=1e-12)
    np.testing.assert_allclose(data[2000:5901:100, 1:8], p.q - dq, atol=1e-12)  # the plan's own samples are kept
    assert export(run, "--format", "csv", "--out", tmp_path / "q.csv", "--rate", "0").returncode == 2


def test_the_pandas_acceleration_limits_refuse_a_faster_motion():
    """robot=panda: |qdd| over Franka's 7.5 rad/s^2 on joint 2 is refused, naming panda_joint2 (the UR5e has none)."""
    from lfd.errors import InputError
    from lfd.export.motion import at_rest_motion, check_limits

    robot = load_robot({"name": "panda"})
    t = np.linspace(0.0, 2.0, 401)
    q = np.tile(robot.home, (len(t), 1))
    q[:, 1] += 0.1 * np.sin(2 * np.pi * t)  # peak qdd 0.1 (2 pi)^2 = 3.9 rad/s^2: inside
    qd = np.gradient(q, t, axis=0)
    tt, _, vv, aa, seg = at_rest_motion(t, q, qd, q[0], 5.0, 2.0)
    check_limits(tt, vv, aa, seg, robot.qd_max, robot.qdd_max, robot.export_joint_names, 5.0, 2.0, 1.0)
    q[:, 1] = robot.home[1] + 0.1 * np.sin(3 * np.pi * t)  # peak 8.9 rad/s^2 > 7.5
    qd = np.gradient(q, t, axis=0)
    tt, _, vv, aa, seg = at_rest_motion(t, q, qd, q[0], 5.0, 2.0)
    with pytest.raises(InputError, match="acceleration over the robot's limit: panda_joint2"):
        check_limits(tt, vv, aa, seg, robot.qd_max, robot.qdd_max, robot.export_joint_names, 5.0, 2.0, 1.0)
    assert load_robot({"name": "ur5e"}).qdd_max is None
