"""demos=rosbag on rosbag2 bags (sqlite3 and mcap) that the tests write with ``rosbags`` itself."""

from __future__ import annotations

import subprocess
from pathlib import Path

import numpy as np
import pytest
from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.typesys import Stores, get_typestore

from lfd.artefacts import ArtefactStore
from lfd.errors import InputError
from lfd.geometry import matrix_to_quat, se3_from_Rp, so3_exp, transform_points
from lfd.mocap.filters import FilterParams, KabschFilter
from lfd.mocap.readers.rosbag import RosbagReader
from lfd.mocap.readers.sources import RosbagParams
from lfd.world.markers import MarkersConfig

TS = get_typestore(Stores.ROS2_HUMBLE)
T = TS.types
STORAGES = {"sqlite3": StoragePlugin.SQLITE3, "mcap": StoragePlugin.MCAP}
T0_NS = 1_734_000_000_123_456_789  # header clock origin (an epoch stamp)
LATENCY_NS = 37_000_000  # receive stamps lag the header stamps, with jitter


def _header(ns: int, frame: str):
    return T["std_msgs/msg/Header"](
        stamp=T["builtin_interfaces/msg/Time"](sec=ns // 10**9, nanosec=ns % 10**9), frame_id=frame
    )


def _pose(M):
    q = matrix_to_quat(M[:3, :3])  # wxyz
    return T["geometry_msgs/msg/Pose"](
        position=T["geometry_msgs/msg/Point"](x=M[0, 3], y=M[1, 3], z=M[2, 3]),
        orientation=T["geometry_msgs/msg/Quaternion"](x=q[1], y=q[2], z=q[3], w=q[0]),
    )


def _tf(ns, frame, child, M):
    q = matrix_to_quat(M[:3, :3])
    return T["geometry_msgs/msg/TransformStamped"](
        header=_header(ns, frame),
        child_frame_id=child,
        transform=T["geometry_msgs/msg/Transform"](
            translation=T["geometry_msgs/msg/Vector3"](x=M[0, 3], y=M[1, 3], z=M[2, 3]),
            rotation=T["geometry_msgs/msg/Quaternion"](x=q[1], y=q[2], z=q[3], w=q[0]),
        ),
    )


def write_bag(path: Path, storage: str, streams: dict[str, tuple[str, list[tuple[int, object]]]]) -> Path:
    """streams: topic -> (msgtype, [(receive stamp ns, message)]), written in receive order."""
    with Writer(path, version=9, storage_plugin=STORAGES[storage]) as w:
        conns = {topic: w.add_connection(topic, typ, typestore=TS) for topic, (typ, _) in streams.items()}
        rows = sorted((recv, topic, msg) for topic, (_, msgs) in streams.items() for recv, msg in msgs)
        for recv, topic, msg in rows:
            w.write(conns[topic], recv, TS.serialize_cdr(msg, streams[topic][0]))
    return path


def trajectory(n=300, rate=100.0):
    """A gripper path in {W}, finger distance, receptacle pose and wrench on header clocks (ns)."""
    k = np.arange(n)
    stamps = T0_NS + (k * 1e9 / rate).astype(np.int64)
    s = k / rate
    T_W_G = np.stack(
        [
            se3_from_Rp(
                so3_exp(np.array([0.2 * np.sin(x), 0.1, 0.3 * x])),
                np.array([0.4 + 0.1 * np.sin(x), 0.05 * x, 0.3 - 0.02 * x]),
            )
            for x in s
        ]
    )
    d = 0.08 - 0.03 * (s / s[-1])
    T_W_R = se3_from_Rp(so3_exp(np.array([0.0, 0.0, 0.4])), np.array([0.5, 0.1, 0.0]))
    wrench = np.stack([np.sin(s), np.cos(s), -9.81 + 0 * s, 0.1 * s, -0.2 * s, 0.01 + 0 * s], 1)
    return stamps, T_W_G, d, T_W_R, wrench


def _marker(ns_, frame, ns, mid, p, text):
    C, V = T["std_msgs/msg/ColorRGBA"], T["geometry_msgs/msg/Vector3"]
    return T["visualization_msgs/msg/Marker"](
        header=_header(ns_, frame),
        ns=ns,
        id=mid,
        type=2,
        action=0,
        pose=_pose(se3_from_Rp(np.eye(3), p)),
        scale=V(x=0.01, y=0.01, z=0.01),
        color=C(r=1.0, g=1.0, b=1.0, a=1.0),
        lifetime=T["builtin_interfaces/msg/Duration"](sec=0, nanosec=0),
        frame_locked=False,
        points=[],
        colors=[],
        texture_resource="",
        texture=T["sensor_msgs/msg/CompressedImage"](header=_header(0, ""), format="", data=np.zeros(0, np.uint8)),
        uv_coordinates=[],
        text=text,
        mesh_resource="",
        mesh_file=T["visualization_msgs/msg/MeshFile"](filename="", data=np.zeros(0, np.uint8)),
        mesh_use_embedded_materials=False,
    )


def rigid_bag(
    path: Path, storage: str, n=300, drop: str | None = None, gripper_as="pose", fingers_as="joint_state"
) -> dict:
    stamps, T_W_G, d, T_W_R, wrench = trajectory(n)
    rng = np.random.default_rng(0)
    recv = stamps + LATENCY_NS + rng.integers(0, 20_000_000, n)  # receive clock: late and jittery
    PS, JS, WS = (
        T["geometry_msgs/msg/PoseStamped"],
        T["sensor_msgs/msg/JointState"],
        T["geometry_msgs/msg/WrenchStamped"],
    )
    V = T["geometry_msgs/msg/Vector3"]
    if gripper_as == "pose":
        gripper = (
            "geometry_msgs/msg/PoseStamped",
            [(int(r), PS(header=_header(int(s), "world"), pose=_pose(M))) for r, s, M in zip(recv, stamps, T_W_G)],
        )
    else:  # one TFMessage per frame carrying a distractor frame and the gripper
        TFM = T["tf2_msgs/msg/TFMessage"]
        gripper = (
            "tf2_msgs/msg/TFMessage",
            [
                (int(r), TFM(transforms=[_tf(int(s), "world", "other", np.eye(4)), _tf(int(s), "world", "gripper", M)]))
                for r, s, M in zip(recv, stamps, T_W_G)
            ],
        )
    streams = {
        "/mocap/gripper/pose": gripper,
        "/tf_static": (
            "tf2_msgs/msg/TFMessage",
            [
                (
                    int(recv[0]),
                    T["tf2_msgs/msg/TFMessage"](transforms=[_tf(int(stamps[0]), "world", "receptacle", T_W_R)]),
                )
            ],
        ),
        "/gripper/joint_states": (
            "sensor_msgs/msg/JointState",
            [
                (
                    int(r),
                    JS(
                        header=_header(int(s), ""),
                        name=["finger_distance"],
                        position=np.array([x]),
                        velocity=np.zeros(0),
                        effort=np.zeros(0),
                    ),
                )
                for r, s, x in zip(recv, stamps, d)
            ],
        ),
        "/ft_sensor/wrench": (
            "geometry_msgs/msg/WrenchStamped",
            [
                (
                    int(r),
                    WS(
                        header=_header(int(s), "ft_sensor"),
                        wrench=T["geometry_msgs/msg/Wrench"](
                            force=V(x=w[0], y=w[1], z=w[2]), torque=V(x=w[3], y=w[4], z=w[5])
                        ),
                    ),
                )
                for r, s, w in zip(recv, stamps, wrench)
            ],
        ),
    }
    if fingers_as == "float64":
        streams["/gripper/joint_states"] = (
            "std_msgs/msg/Float64",
            [(int(r), T["std_msgs/msg/Float64"](data=x)) for r, x in zip(recv, d)],
        )
    if drop:
        del streams[drop]
    write_bag(path, storage, streams)
    return {"stamps": stamps, "T_W_G": T_W_G, "d": d, "T_W_R": T_W_R, "wrench": wrench, "recv": recv}


def params(**kw) -> RosbagParams:
    topics = {"receptacle": "/tf_static", **kw.pop("topics", {})}
    return RosbagParams(path="unused", topics=topics, **kw)


@pytest.mark.parametrize("storage", ["sqlite3", "mcap"])
def test_rigid_body_bag_gives_virtual_markers_on_header_clock(tmp_path, storage):
    truth = rigid_bag(tmp_path / "trial_07", storage)
    mk = MarkersConfig()
    rec = RosbagReader(params(), mk).read(tmp_path / "trial_07")
    assert rec.trial == "trial_07" and rec.labels == [*mk.gripper_names, *mk.fingers, *mk.receptacle_names]
    # the header clock, not the receive clock (which lags 37..57 ms with jitter)
    np.testing.assert_allclose(rec.t, (truth["stamps"] - truth["stamps"][0]) * 1e-9, atol=1e-12)
    recv_t = (truth["recv"] - truth["recv"][0]) * 1e-9
    assert np.abs(rec.t - recv_t).max() > 5e-3
    ng = len(mk.gripper)
    np.testing.assert_allclose(
        rec.markers[:, :ng], transform_points(truth["T_W_G"][:, None], mk.gripper_points()[None]), atol=1e-9
    )
    F = rec.markers[:, ng : ng + 2]
    np.testing.assert_allclose(
        np.linalg.norm(F[:, 0] - F[:, 1], axis=1) - mk.finger_marker_offset, truth["d"], atol=1e-9
    )
    np.testing.assert_allclose(
        rec.markers[:, ng + 2 :],
        np.broadcast_to(transform_points(truth["T_W_R"], mk.receptacle_points()), (300, 4, 3)),
        atol=1e-9,
    )
    np.testing.assert_allclose(rec.wrench_t, rec.t, atol=1e-12)
    np.testing.assert_allclose(rec.wrench, truth["wrench"], atol=1e-12)
    assert "'world'" in rec.units_note and "'ft_sensor'" in rec.units_note


def test_virtual_markers_pass_the_filter_unchanged(tmp_path):
    truth = rigid_bag(tmp_path / "b", "mcap")
    mk = MarkersConfig()
    rec = RosbagReader(params(), mk).read(tmp_path / "b")
    traj, _ = KabschFilter(FilterParams()).process(rec, mk)
    T_R_W = np.linalg.inv(truth["T_W_R"])
    T_R_G = T_R_W @ truth["T_W_G"]
    np.testing.assert_allclose(traj.p_R_G, T_R_G[:, :3, 3], atol=1e-6)
    np.testing.assert_allclose(traj.d_G, truth["d"], atol=1e-6)


def test_tf_message_picks_the_child_frame(tmp_path):
    truth = rigid_bag(tmp_path / "tf", "sqlite3", gripper_as="tf")
    mk = MarkersConfig()
    rec = RosbagReader(params(), mk).read(tmp_path / "tf")
    np.testing.assert_allclose(rec.markers[:, 0], transform_points(truth["T_W_G"], mk.gripper_points()[0]), atol=1e-9)


@pytest.mark.parametrize("storage", ["sqlite3", "mcap"])
def test_marker_array_labels_and_missing_markers(tmp_path, storage):
    stamps, T_W_G, *_ = trajectory(50)
    MA = T["visualization_msgs/msg/MarkerArray"]
    pts = {"A": np.array([0.1, 0.2, 0.3]), "B": np.array([-0.1, 0.0, 0.5])}
    msgs = []
    for i, s in enumerate(stamps):
        marks = [
            _marker(int(s), "mocap", "lab", j, p + 0.001 * i, name)
            for j, (name, p) in enumerate(pts.items())
            if not (name == "B" and i == 10)
        ]  # B occluded at frame 10
        msgs.append((int(s) + LATENCY_NS, MA(markers=marks)))
    write_bag(tmp_path / "arr", storage, {"/markers": ("visualization_msgs/msg/MarkerArray", msgs)})
    rec = RosbagReader(params(topics={"markers": "/markers", "wrench": None}), MarkersConfig()).read(tmp_path / "arr")
    assert rec.labels == ["A", "B"] and rec.wrench is None
    np.testing.assert_allclose(rec.t, (stamps - stamps[0]) * 1e-9, atol=1e-12)
    np.testing.assert_allclose(rec.markers[3, 1], pts["B"] + 0.003, atol=1e-12)
    assert np.isnan(rec.markers[10, 1]).all() and np.isfinite(rec.markers[10, 0]).all()
    rec = RosbagReader(
        params(topics={"markers": "/markers", "wrench": None}, marker_label="ns_id"), MarkersConfig()
    ).read(tmp_path / "arr")
    assert rec.labels == ["lab/0", "lab/1"]


@pytest.mark.parametrize("storage", ["sqlite3", "mcap"])
def test_missing_topic_is_one_line_naming_bag_and_topic(tmp_path, storage):
    rigid_bag(tmp_path / "nofinger", storage, n=20, drop="/gripper/joint_states")
    with pytest.raises(InputError) as e:
        RosbagReader(params(), MarkersConfig()).read(tmp_path / "nofinger")
    msg = str(e.value)
    assert "nofinger" in msg and "'/gripper/joint_states'" in msg and "/mocap/gripper/pose" in msg and "\n" not in msg


def test_bag_without_messages_and_topic_without_messages(tmp_path):
    write_bag(tmp_path / "empty", "mcap", {"/mocap/gripper/pose": ("geometry_msgs/msg/PoseStamped", [])})
    with pytest.raises(InputError, match=r"empty: the bag has no messages"):
        RosbagReader(params(), MarkersConfig()).read(tmp_path / "empty")
    stamps = trajectory(5)[0]
    write_bag(
        tmp_path / "half",
        "sqlite3",
        {
            "/mocap/gripper/pose": ("geometry_msgs/msg/PoseStamped", []),
            "/markers": (
                "visualization_msgs/msg/MarkerArray",
                [(int(stamps[0]), T["visualization_msgs/msg/MarkerArray"](markers=[]))],
            ),
        },
    )
    with pytest.raises(InputError, match=r"half: topic '/mocap/gripper/pose' \(demos.topics.gripper\) has no messages"):
        RosbagReader(params(), MarkersConfig()).read(tmp_path / "half")


def test_wrong_message_type_is_refused(tmp_path):
    rigid_bag(tmp_path / "f64", "mcap", n=20, fingers_as="float64")
    with pytest.raises(
        InputError,
        match=r"f64: topic '/gripper/joint_states' \(demos.topics.fingers\) is "
        r"std_msgs/msg/Float64; expected sensor_msgs/msg/JointState",
    ):
        RosbagReader(params(), MarkersConfig()).read(tmp_path / "f64")


def test_cli_demos_rosbag_runs_the_filter_and_fails_in_one_line(tmp_path, lfd_cli):
    truth = rigid_bag(tmp_path / "bags" / "t0", "mcap", n=300)
    rigid_bag(tmp_path / "bags" / "t1", "sqlite3", n=300)
    base = [lfd_cli, "demos=rosbag", "demos.topics.receptacle=/tf_static", "stages=[demos,filter]"]
    r = subprocess.run(
        [*base, f"demos.path={tmp_path}/bags/*", f"run_dir={tmp_path}/run"], capture_output=True, text=True, timeout=300
    )
    assert r.returncode == 0, r.stderr[-2000:]
    store = ArtefactStore(tmp_path / "run")
    recs = store.load("demos")["recordings"]
    assert [x.trial for x in recs] == ["t0", "t1"]
    traj = store.load("filter")["trajectories"][0]
    T_R_G = np.linalg.inv(truth["T_W_R"]) @ truth["T_W_G"]
    # the default filter smooths: a few micrometres at the ends of the trial
    np.testing.assert_allclose(traj.p_R_G, T_R_G[:, :3, 3], atol=2e-5)
    np.testing.assert_allclose(traj.d_G, truth["d"], atol=2e-5)

    rigid_bag(tmp_path / "bad" / "t0", "mcap", n=300, drop="/ft_sensor/wrench")
    r = subprocess.run(
        [*base, f"demos.path={tmp_path}/bad/*", f"run_dir={tmp_path}/run2"], capture_output=True, text=True, timeout=300
    )
    assert r.returncode != 0 and "Traceback" not in r.stderr
    err = [ln for ln in r.stderr.splitlines() if "'/ft_sensor/wrench'" in ln]
    assert len(err) == 1 and "bad/t0" in err[0], r.stderr


def test_wrench_sign_and_tare(tmp_path):
    truth = rigid_bag(tmp_path / "w", "sqlite3", n=200)
    rec = RosbagReader(params(wrench_sign=-1, tare_s=0.5), MarkersConfig()).read(tmp_path / "w")
    w = -truth["wrench"]
    np.testing.assert_allclose(rec.wrench, w - w[:51].mean(0), atol=1e-12)  # 0 .. 0.5 s at 100 Hz: 51 samples


def test_missing_wrench_topic_says_how_to_go_without(tmp_path):
    rigid_bag(tmp_path / "noft", "mcap", n=20, drop="/ft_sensor/wrench")
    with pytest.raises(InputError, match=r"noft: topic '/ft_sensor/wrench' .* demos.topics.wrench=null"):
        RosbagReader(params(), MarkersConfig()).read(tmp_path / "noft")
    rec = RosbagReader(params(topics={"wrench": None}), MarkersConfig()).read(tmp_path / "noft")
    assert rec.wrench is None and rec.wrench_t is None


@pytest.mark.parametrize("damage", ["metadata", "truncated"])
def test_damaged_bag_is_one_line(tmp_path, damage):
    rigid_bag(tmp_path / "bad", "mcap", n=50)
    if damage == "metadata":
        (tmp_path / "bad" / "metadata.yaml").write_text("rosbag2_bagfile_information: [\n")
    else:
        f = next((tmp_path / "bad").glob("*.mcap"))
        f.write_bytes(f.read_bytes()[: f.stat().st_size // 2])
    with pytest.raises(InputError) as e:
        RosbagReader(params(), MarkersConfig()).read(tmp_path / "bad")
    assert str(tmp_path / "bad") in str(e.value) and "\n" not in str(e.value)


def test_recorded_span_of_bags_is_the_duration_the_reader_finds(tmp_path):
    """The memory pre-flight's count and duration of rosbag demonstrations, from metadata.yaml only,
    are those the reader finds (the receive clock lags the header one by tens of ms)."""
    for name in ("trial_a", "trial_b"):
        rigid_bag(tmp_path / name, "sqlite3")
    p = RosbagParams(path=str(tmp_path / "trial_*"), topics={"receptacle": "/tf_static"})
    rec = RosbagReader(p, MarkersConfig()).read(tmp_path / "trial_a")
    n, span = p.recorded_span()
    assert n == 2
    assert span == pytest.approx(rec.t[-1] - rec.t[0], abs=0.1)
