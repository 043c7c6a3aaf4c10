"""ROS 2 bags (``demos=rosbag``): rosbag2 folders, sqlite3 or mcap storage, read with ``rosbags``.

One bag = one trial. Which topic carries what comes from the topic map (``RosbagTopics``); the
message type of each topic is taken from the bag, so one map serves both mocap layouts:

* ``markers``: ``visualization_msgs/msg/MarkerArray``, one array per mocap frame. Each marker's
  label is its ``text``, ``ns``, ``id`` or ``ns/id`` (``marker_label``); a label's position is
  ``pose.position``; a label absent from a frame is a missing sample (NaN). DELETE / DELETEALL
  markers are skipped. The frame time is the first marker's ``header.stamp``.
* rigid bodies: ``gripper`` and ``receptacle`` poses as ``geometry_msgs/msg/PoseStamped``,
  ``TransformStamped`` or ``tf2_msgs/msg/TFMessage`` (then the transform whose ``child_frame_id``
  is ``gripper_frame`` / ``receptacle_frame``; ``/tf_static`` works for a fixed receptacle), and
  the finger distance from a ``sensor_msgs/msg/JointState`` (the position of ``finger_joint``, m).
  The motion capture already solved the bodies, so virtual markers are placed at the ``markers``
  layout points of each body (and the two finger markers at +-(d + finger_marker_offset)/2 on the
  x axis of {G}); the filter stage then runs unchanged and recovers the same poses. The frame clock
  is the gripper's; receptacle pose and finger distance are interpolated onto it (held at the ends).

The F/T sensor is a ``geometry_msgs/msg/WrenchStamped`` topic (``wrench``, optional), taken as the
wrench on {R} in {R} after ``wrench_sign`` and ``tare_s`` (as for C3D).

Clocks: every time is the message's ``header.stamp``, never the bag's receive stamp (which adds
transport latency and reorders messages); samples are sorted by their header stamps.
``std_msgs/msg/Float64`` has no header and is refused for the fingers. Times are seconds from the first mocap
frame's stamp, the same origin for the wrench. ROS is SI (m, s, N, N*m): nothing is scaled. The ``frame_id``
of every topic is recorded in ``units_note``; mocap topics in different frames are refused. Messages are
decoded with the definitions the bag carries, else with the ``ros_distro``'s standard types (``rosbags``' own
type store, no ROS install).
"""

from __future__ import annotations

import glob
from pathlib import Path

import numpy as np

from lfd.errors import InputError
from lfd.geometry import interp_se3, quat_to_matrix, transform_points
from lfd.mocap.readers.common import check_time, clean_coordinates, clean_wrench
from lfd.types import MarkerRecording
from lfd.world.markers import FINGER_MARKER_HEIGHT, MarkersConfig

MARKER_ARRAY = "visualization_msgs/msg/MarkerArray"
POSE_TYPES = ("geometry_msgs/msg/PoseStamped", "geometry_msgs/msg/TransformStamped", "tf2_msgs/msg/TFMessage")
JOINT_STATE = "sensor_msgs/msg/JointState"
WRENCH_STAMPED = "geometry_msgs/msg/WrenchStamped"
DISTROS = ("foxy", "galactic", "humble", "iron", "jazzy", "kilted")
_DELETE_ACTIONS = (2, 3)  # visualization_msgs/Marker DELETE, DELETEALL


def rosbag_span(folder) -> float | None:
    """The bag's duration, s, from its ``metadata.yaml`` only (the receive clock: the memory pre-flight,
    ``lfd.limits``); None when it does not tell (the reader says what is wrong)."""
    import yaml

    try:
        with open(Path(folder) / "metadata.yaml", "rb") as f:
            meta = yaml.safe_load(f.read(1 << 20))
        span = float(meta["rosbag2_bagfile_information"]["duration"]["nanoseconds"]) * 1e-9
    except (OSError, yaml.YAMLError, KeyError, TypeError, ValueError):
        return None
    return span if span > 0 and np.isfinite(span) else None


def bag_folders(pattern: str) -> list[Path]:
    """rosbag2 folders (holding metadata.yaml) matched by ``pattern``, directly or through a file inside."""
    found: dict[Path, None] = {}
    for p in sorted(Path(x) for x in glob.glob(str(Path(pattern).expanduser()), recursive=True)):
        d = p if p.is_dir() else p.parent
        if (d / "metadata.yaml").is_file():
            found[d] = None
    if not found:
        raise InputError(
            f"demos.path={pattern!r}: no rosbag2 folders (with metadata.yaml) match; "
            "expected a glob such as data/bags/*"
        )
    return list(found)


def _one_line(e: Exception) -> str:
    """A library's message (YAML errors span several lines) as one line."""
    return f"{type(e).__name__}: " + " ".join(str(e).split())


def _stamp_ns(header) -> int:
    return int(header.stamp.sec) * 1_000_000_000 + int(header.stamp.nanosec)


class _Bag:
    """An open bag: its topics, and decoded messages of one topic with their header stamps (ns)."""

    def __init__(self, reader, path: Path):
        self.reader, self.path = reader, path
        self.types = {c.topic: c.msgtype for c in reader.connections}

    def messages(self, topic: str, role: str, allowed: tuple[str, ...]):
        if topic not in self.types:
            have = ", ".join(sorted(self.types)) or "none"
            hint = "; set demos.topics.wrench=null for a bag without F/T data" if role == "wrench" else ""
            raise InputError(
                f"{self.path}: topic {topic!r} (demos.topics.{role}) not in the bag; its topics: {have}{hint}"
            )
        msgtype = self.types[topic]
        if msgtype not in allowed:
            raise InputError(
                f"{self.path}: topic {topic!r} (demos.topics.{role}) is {msgtype}; expected {' or '.join(allowed)}"
            )
        conns = [c for c in self.reader.connections if c.topic == topic]
        try:
            out = [self.reader.deserialize(raw, c.msgtype) for c, _, raw in self.reader.messages(connections=conns)]
        except Exception as e:  # noqa: BLE001 - a corrupt chunk or a wrong definition: one line
            raise InputError(f"{self.path}: topic {topic!r} unreadable ({_one_line(e)})") from None
        if not out:
            raise InputError(
                f"{self.path}: topic {topic!r} (demos.topics.{role}) has no messages; expected a {msgtype} stream"
            )
        return msgtype, out


def _transforms(msgtype: str, msgs, child: str | None, bag: Path, topic: str):
    """(stamps ns (n,), T (n,4,4), frame_id) of a pose topic; TF: the transforms with ``child_frame_id``."""
    stamps, T, frames = [], [], set()
    for m in msgs:
        if msgtype == "geometry_msgs/msg/PoseStamped":
            items = [(m.header, m.pose.position, m.pose.orientation)]
        else:
            tfs = m.transforms if msgtype == "tf2_msgs/msg/TFMessage" else [m]
            items = [
                (x.header, x.transform.translation, x.transform.rotation)
                for x in tfs
                if child is None or x.child_frame_id == child
            ]
        for h, p, q in items:
            M = np.eye(4)
            M[:3, :3] = quat_to_matrix([q.w, q.x, q.y, q.z])
            M[:3, 3] = (p.x, p.y, p.z)
            stamps.append(_stamp_ns(h))
            T.append(M)
            frames.add(h.frame_id)
    if not stamps:
        raise InputError(f"{bag}: topic {topic!r} has no transform with child_frame_id {child!r}")
    if len(frames) > 1:
        raise InputError(f"{bag}: topic {topic!r} mixes frames {sorted(frames)}; expected one mocap frame")
    return np.asarray(stamps, np.int64), np.asarray(T), frames.pop()


def _increasing(stamps: np.ndarray, *values):
    """Samples sorted by stamp, repeated stamps dropped (for interpolation onto the frame clock)."""
    order = np.argsort(stamps, kind="stable")
    s = stamps[order]
    keep = np.r_[True, np.diff(s) > 0]
    return (s[keep], *(v[order][keep] for v in values))


class RosbagReader:
    """Reads one bag into a MarkerRecording with the options of ``RosbagParams``."""

    def __init__(self, params, markers: MarkersConfig):
        from rosbags.typesys import Stores, get_typestore  # heavy (~1 s): only when bags are read

        self.p = params
        self.markers = markers
        self.typestore = get_typestore(getattr(Stores, f"ROS2_{params.ros_distro.upper()}"))

    def read(self, path) -> MarkerRecording:
        from rosbags.highlevel import AnyReader

        path = Path(path)
        try:
            reader = AnyReader([path], default_typestore=self.typestore)
            reader.open()
        except Exception as e:  # noqa: BLE001 - any reader failure is one line naming the bag
            raise InputError(f"{path}: not a readable rosbag2 folder ({_one_line(e)})") from None
        try:
            bag = _Bag(reader, path)
            if reader.message_count == 0:
                raise InputError(f"{path}: the bag has no messages; expected a recorded trial")
            return self._read(bag)
        finally:
            reader.close()

    def _read(self, bag: _Bag) -> MarkerRecording:
        tp = self.p.topics
        notes = ["rosbag2, header stamps, SI"]
        if tp.markers:
            stamps, labels, Y, frame = self._marker_arrays(bag)
        else:
            stamps, labels, Y, frame = self._rigid_bodies(bag, notes)
        notes.insert(1, f"mocap frame {frame!r}")
        order = np.argsort(stamps, kind="stable")  # receive order is transport order, not capture order
        stamps, Y = stamps[order], Y[order]
        t0 = int(stamps[0])
        t = (stamps - t0) * 1e-9
        check_time(t, bag.path)
        Y = clean_coordinates(Y, notes)
        wrench_t = wrench = None
        if tp.wrench:
            wrench_t, wrench, wframe = self._wrench(bag, t0)
            notes.append(
                f"wrench frame {wframe!r} taken as {{R}}" + (" (sign flipped)" if self.p.wrench_sign < 0 else "")
            )
            wrench_t, wrench = clean_wrench(wrench_t, wrench, bag.path, notes)
        notes.append(f"t = 0 at stamp {t0 // 10**9}.{t0 % 10**9:09d} s")
        return MarkerRecording(
            trial=bag.path.name,
            t=t,
            labels=labels,
            markers=Y,
            wrench_t=wrench_t,
            wrench=wrench,
            source=str(bag.path),
            units_note="; ".join(notes),
        )

    # ------------------------------------------------------------------ mocap layouts
    def _marker_arrays(self, bag: _Bag):
        tp = self.p.topics
        _, msgs = bag.messages(tp.markers, "markers", (MARKER_ARRAY,))
        how = self.p.marker_label
        labels: dict[str, int] = {}
        frames_ids: set[str] = set()
        stamps, rows = [], []
        for m in msgs:
            live = [mk for mk in m.markers if mk.action not in _DELETE_ACTIONS]
            if not live:
                continue
            row = {}
            for mk in live:
                lab = {"text": mk.text, "ns": mk.ns, "id": str(mk.id), "ns_id": f"{mk.ns}/{mk.id}"}[how]
                if not lab:
                    raise InputError(
                        f"{bag.path}: topic {tp.markers!r}: a marker (ns {mk.ns!r}, id {mk.id}) has an "
                        f"empty {how}; set demos.marker_label to text, ns, id or ns_id"
                    )
                labels.setdefault(lab, len(labels))
                row[lab] = (mk.pose.position.x, mk.pose.position.y, mk.pose.position.z)
                frames_ids.add(mk.header.frame_id)
            stamps.append(_stamp_ns(live[0].header))
            rows.append(row)
        if not rows:
            raise InputError(f"{bag.path}: topic {tp.markers!r} has only DELETE markers; expected marker positions")
        if len(frames_ids) > 1:
            raise InputError(
                f"{bag.path}: topic {tp.markers!r} mixes frames {sorted(frames_ids)}; expected one mocap frame"
            )
        Y = np.full((len(rows), len(labels), 3), np.nan)
        for i, row in enumerate(rows):
            for lab, xyz in row.items():
                Y[i, labels[lab]] = xyz
        return np.asarray(stamps, np.int64), list(labels), Y, frames_ids.pop()

    def _rigid_bodies(self, bag: _Bag, notes: list[str]):
        tp, mk = self.p.topics, self.markers
        gt, gmsgs = bag.messages(tp.gripper, "gripper", POSE_TYPES)
        stamps, T_W_G, frame = _transforms(
            gt, gmsgs, tp.gripper_frame if gt != POSE_TYPES[0] else None, bag.path, tp.gripper
        )
        rt, rmsgs = bag.messages(tp.receptacle, "receptacle", POSE_TYPES)
        rs, T_W_R, rframe = _transforms(
            rt, rmsgs, tp.receptacle_frame if rt != POSE_TYPES[0] else None, bag.path, tp.receptacle
        )
        if rframe != frame:
            raise InputError(
                f"{bag.path}: receptacle pose in frame {rframe!r}, gripper pose in {frame!r}; "
                "expected both in the one mocap frame"
            )
        rs, T_W_R = _increasing(rs, T_W_R)
        T_W_R = interp_se3(stamps * 1e-9, rs * 1e-9, T_W_R)
        _, fmsgs = bag.messages(tp.fingers, "fingers", (JOINT_STATE,))
        fs, fd = [], []
        for m in fmsgs:
            names = list(m.name)
            if tp.finger_joint not in names:
                raise InputError(
                    f"{bag.path}: topic {tp.fingers!r} has no joint {tp.finger_joint!r} "
                    f"(demos.topics.finger_joint); its joints: {', '.join(names) or 'none'}"
                )
            fs.append(_stamp_ns(m.header))
            fd.append(float(m.position[names.index(tp.finger_joint)]))
        fs, fd = _increasing(np.asarray(fs, np.int64), np.asarray(fd))
        d = np.interp(stamps * 1e-9, fs * 1e-9, fd)
        n = len(stamps)
        pg = transform_points(T_W_G[:, None], mk.gripper_points()[None])
        half = (d + mk.finger_marker_offset) / 2
        f = np.zeros((n, 2, 3))
        f[:, 0, 0], f[:, 1, 0] = half, -half
        f[:, :, 2] = -FINGER_MARKER_HEIGHT
        pf = transform_points(T_W_G[:, None], f)
        pr = transform_points(T_W_R[:, None], mk.receptacle_points()[None])
        notes.append("virtual markers at the markers layout from rigid-body poses")
        labels = [*mk.gripper_names, *mk.fingers, *mk.receptacle_names]
        return stamps, labels, np.concatenate([pg, pf, pr], 1), frame

    def _wrench(self, bag: _Bag, t0: int):
        _, msgs = bag.messages(self.p.topics.wrench, "wrench", (WRENCH_STAMPED,))
        t = np.array([(_stamp_ns(m.header) - t0) * 1e-9 for m in msgs])
        w = np.array(
            [
                [
                    m.wrench.force.x,
                    m.wrench.force.y,
                    m.wrench.force.z,
                    m.wrench.torque.x,
                    m.wrench.torque.y,
                    m.wrench.torque.z,
                ]
                for m in msgs
            ]
        ) * float(self.p.wrench_sign)
        check_time(t, bag.path)
        order = np.argsort(t, kind="stable")
        t, w = t[order], w[order]
        if self.p.tare_s > 0:
            m = (t <= t[0] + self.p.tare_s) & np.isfinite(w).all(1)
            if m.any():
                w = w - w[m].mean(0)
        frames = sorted({m.header.frame_id for m in msgs})
        return t, w, ",".join(frames)
