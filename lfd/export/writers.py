"""The plan as files: a rosbag2 folder (mcap storage) and a CSV.

Both carry a mark of lfd-export (the bag's ``metadata.yaml`` custom data ``lfd_export``, the CSV's
first line ``# lfd-export``). An existing output is refused; with ``force`` it is replaced only if
it carries that mark, so a file or folder lfd-export did not write is never replaced. Each output
is written under a temporary name beside the target and renamed into place.

The bag is in the rosbag2 format ROS 2 Humble writes (``metadata.yaml`` version 5, QoS profiles
with numeric policies, mcap storage): Humble plays it (with ``ros-humble-rosbag2-storage-mcap``)
and so do Jazzy and later, which read every older version; a version 8/9 bag as Jazzy writes it
does not play on Humble. Receive stamps are real times: the export's wall clock at the start of
the trajectory, each gripper command at its time along it.

Bag topics:
    /lfd/joint_trajectory      trajectory_msgs/msg/JointTrajectory (one message at the start):
                               joint_names, positions (rad), velocities (rad/s), accelerations
                               (rad/s^2), time_from_start; header stamp 0 = "start on receipt", as
                               joint_trajectory_controller reads it
    /lfd/gripper_command       control_msgs/msg/GripperCommand, one per change of the command, at its
                               time: the goal's ``command`` for ros2_kortex's action
                               /robotiq_gripper_controller/gripper_cmd (control_msgs/action/
                               GripperCommand): position = knuckle angle, rad (0 open .. 0.81 closed),
                               max_effort
    /lfd/impedance_gains       std_msgs/msg/Float64MultiArray, dims stiffness_damping (2) x joint (7):
                               stiffness N*m/rad then damping N*m*s/rad, in joint_names order
    /lfd/joint_offsets         std_msgs/msg/Float64MultiArray (7): the dq subtracted from q_hat, rad
CSV columns: t_s, <joint>_rad..., <joint>_rad_s..., <joint>_rad_s2..., finger_distance_m,
gripper_position, gripper_knuckle_rad; the gains, offsets, joint names and the base pose in ``#``
comment lines above the header.
"""

from __future__ import annotations

import json
import os
import shutil
import tempfile
import time
from pathlib import Path

import numpy as np
import yaml

from lfd.errors import InputError
from lfd.export.plan import RobotPlan, knuckle_position

MARK = "lfd-export"
BAG_KEY = "lfd_export"  # the custom_data key in metadata.yaml
FORMAT_VERSION = 2
BAG_VERSION = 5  # rosbag2 metadata as Humble writes it: Humble and every later distribution play it
GRIPPER_TOPIC = "/lfd/gripper_command"
GRIPPER_ACTION = "/robotiq_gripper_controller/gripper_cmd"  # ros2_kortex's action for the Robotiq 2F-85
GRIPPER_MAX_EFFORT = 100.0  # the goal's max_effort, as ros2_kortex's README sends it
GRIPPER_STEP_RAD = 1e-3  # a new gripper command when the knuckle target moves by this much
GRIPPER_COMMAND_MSG = "float64 position\nfloat64 max_effort\n"  # control_msgs/msg/GripperCommand (Humble, Jazzy)


def _ours(path: Path) -> bool:
    try:
        if path.is_dir() and (path / "meta" / "lfd_export.json").is_file():  # our LeRobot dataset
            return (path / "meta" / "info.json").is_file()
        if path.is_dir():  # our bag, holding nothing but what the writer puts there
            extra = [p.name for p in path.iterdir() if p.name != "metadata.yaml" and p.suffix != ".mcap"]
            return not extra and f" {BAG_KEY}: " in (path / "metadata.yaml").read_text(errors="replace")
        with open(path, "rb") as f:
            return f.readline().startswith(f"# {MARK}".encode())
    except OSError:
        return False


def check_target(path: Path, force: bool) -> None:
    if not (path.exists() or path.is_symlink()):
        if not path.parent.is_dir():
            raise InputError(f"--out {path}: folder {path.parent} does not exist")
        return
    if not force:
        raise InputError(
            f"--out {path}: exists; refusing to overwrite (pass --force to replace an earlier lfd-export output)"
        )
    if path.is_symlink() or not _ours(path):
        raise InputError(
            f"--out {path}: exists and was not written by lfd-export; refusing to replace it, even with --force"
        )


def _put_in_place(tmp: Path, path: Path) -> None:
    """Rename ``tmp`` onto ``path`` (an earlier output of ours, if any, is removed after)."""
    old = None
    if path.exists():
        old = path.with_name(f".{path.name}.old-{os.getpid()}")
        os.replace(path, old)
    os.replace(tmp, path)
    if old is not None:
        shutil.rmtree(old) if old.is_dir() else old.unlink()


def _meta(plan: RobotPlan) -> dict:
    return {
        "format": FORMAT_VERSION,
        "joint_names": plan.joint_names,
        "controller": plan.controller,
        "units": {
            "t": "s",
            "q": "rad",
            "qd": "rad/s",
            "finger_distance": "m",
            "gripper_position": "0 open .. 1 closed",
            "stiffness": "N*m/rad",
            "damping": "N*m*s/rad",
            "joint_offsets": "rad",
        },
        "stiffness": plan.stiffness.tolist(),
        "damping": plan.damping.tolist(),
        "joint_offsets": plan.joint_offsets.tolist(),
        "joints": "measured-joint targets: q_hat - joint_offsets",
        "T_R_S": plan.T_R_S.tolist(),
        "T_R_S_calibrated": None if plan.T_R_S_calibrated is None else plan.T_R_S_calibrated.tolist(),
        "source": plan.source,
        "notes": plan.notes,
    }


def write_csv(plan: RobotPlan, path: Path, force: bool = False) -> Path:
    path = Path(path)
    check_target(path, force)
    meta = _meta(plan)
    head = [f"# {MARK} {json.dumps({'format': FORMAT_VERSION})}"]
    head += [
        f"# {k}: {json.dumps(meta[k])}"
        for k in (
            "joint_names",
            "stiffness",
            "damping",
            "joint_offsets",
            "joints",
            "T_R_S",
            "T_R_S_calibrated",
            "source",
            "notes",
            "units",
        )
    ]
    cols = [
        "t_s",
        *[f"{j}_rad" for j in plan.joint_names],
        *[f"{j}_rad_s" for j in plan.joint_names],
        *[f"{j}_rad_s2" for j in plan.joint_names],
        "finger_distance_m",
        "gripper_position",
        "gripper_knuckle_rad",
    ]
    data = np.column_stack(
        [
            plan.t,
            plan.q,
            plan.qd,
            plan.qdd,
            plan.finger_distance,
            plan.gripper_position,
            knuckle_position(plan.gripper_position),
        ]
    )
    lines = [*head, ",".join(cols), *(",".join(repr(float(x)) for x in row) for row in data)]
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "w") as f:
            f.write("\n".join(lines) + "\n")
        os.chmod(tmp, 0o666 & ~_umask())
        _put_in_place(Path(tmp), path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return path


def _umask() -> int:
    old = os.umask(0o022)
    os.umask(old)
    return old


def _duration(T, seconds: float):
    ns = int(round(seconds * 1e9))
    return T["builtin_interfaces/msg/Duration"](sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)


def gripper_commands(plan: RobotPlan) -> tuple[np.ndarray, np.ndarray]:
    """(times s, knuckle targets rad) of the gripper goals: the first, every change of at least
    GRIPPER_STEP_RAD since the last goal sent, and the last."""
    k = knuckle_position(plan.gripper_position)
    keep, last = [0], k[0]
    for i in range(1, len(k)):
        if abs(k[i] - last) >= GRIPPER_STEP_RAD:
            keep.append(i)
            last = k[i]
    if keep[-1] != len(k) - 1:
        keep.append(len(k) - 1)
    return plan.t[keep], k[keep]


def humble_metadata(text: str) -> str:
    """rosbags' version-8 ``metadata.yaml`` rewritten as version 5, the format Humble writes and reads."""
    info = yaml.safe_load(text)["rosbag2_bagfile_information"]
    # version 8's QoS text is Humble's (numeric policies); the keys Humble does not know are dropped
    topics = [
        {
            "topic_metadata": {
                k: tm["topic_metadata"][k] for k in ("name", "type", "serialization_format", "offered_qos_profiles")
            },
            "message_count": tm["message_count"],
        }
        for tm in info["topics_with_message_count"]
    ]
    out = {
        "version": BAG_VERSION,
        **{k: info[k] for k in ("storage_identifier", "duration", "starting_time", "message_count")},
        "topics_with_message_count": topics,
        **{k: info.get(k, "") for k in ("compression_format", "compression_mode")},
        "relative_file_paths": info["relative_file_paths"],
        "files": info["files"],
        "custom_data": info.get("custom_data") or {},
    }  # read by Iron and later; Humble passes over it
    return yaml.safe_dump({"rosbag2_bagfile_information": out}, sort_keys=False)


def write_mcap(plan: RobotPlan, path: Path, force: bool = False, start_ns: int | None = None) -> Path:
    """The bag at ``path``; ``start_ns``: the receive stamp of the trajectory (default: now, ns since the epoch)."""
    from rosbags.interfaces import Qos, QosDurability, QosHistory, QosLiveliness, QosReliability, QosTime
    from rosbags.rosbag2 import StoragePlugin, Writer  # heavy (~1 s): only when a bag is written
    from rosbags.typesys import Stores, get_types_from_msg, get_typestore

    path = Path(path)
    check_target(path, force)
    start_ns = time.time_ns() if start_ns is None else int(start_ns)
    ts = get_typestore(Stores.ROS2_HUMBLE)
    ts.register(get_types_from_msg(GRIPPER_COMMAND_MSG, "control_msgs/msg/GripperCommand"))
    T = ts.types
    JT, JTP = T["trajectory_msgs/msg/JointTrajectory"], T["trajectory_msgs/msg/JointTrajectoryPoint"]
    F64A, Lay, Dim = (
        T["std_msgs/msg/Float64MultiArray"],
        T["std_msgs/msg/MultiArrayLayout"],
        T["std_msgs/msg/MultiArrayDimension"],
    )
    header = T["std_msgs/msg/Header"](stamp=T["builtin_interfaces/msg/Time"](sec=0, nanosec=0), frame_id="")
    empty = np.zeros(0)
    arm = JT(
        header=header,
        joint_names=list(plan.joint_names),
        points=[
            JTP(
                positions=q.copy(),
                velocities=qd.copy(),
                accelerations=qdd.copy(),
                effort=empty,
                time_from_start=_duration(T, t),
            )
            for t, q, qd, qdd in zip(plan.t, plan.q, plan.qd, plan.qdd)
        ],
    )
    gains = F64A(
        layout=Lay(
            dim=[Dim(label="stiffness_damping", size=2, stride=14), Dim(label="joint", size=7, stride=7)], data_offset=0
        ),
        data=np.concatenate([plan.stiffness, plan.damping]),
    )
    offsets = F64A(
        layout=Lay(dim=[Dim(label="joint", size=7, stride=7)], data_offset=0), data=plan.joint_offsets.copy()
    )
    GC = T["control_msgs/msg/GripperCommand"]
    messages = [
        ("/lfd/joint_trajectory", start_ns, arm),
        ("/lfd/impedance_gains", start_ns, gains),
        ("/lfd/joint_offsets", start_ns, offsets),
    ]
    messages += [
        (GRIPPER_TOPIC, start_ns + int(round(t * 1e9)), GC(position=float(k), max_effort=GRIPPER_MAX_EFFORT))
        for t, k in zip(*gripper_commands(plan))
    ]
    # reliable, volatile, keep last 10, no deadline/lifespan: what a publisher of commands offers; written
    # with numeric policies (in metadata.yaml and in the mcap channels) as Humble reads them
    unset = QosTime(sec=0, nsec=0)
    qos = Qos(
        QosHistory.KEEP_LAST,
        10,
        QosReliability.RELIABLE,
        QosDurability.VOLATILE,
        unset,
        unset,
        QosLiveliness.AUTOMATIC,
        unset,
        False,
    )
    tmp = Path(tempfile.mkdtemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp"))
    bag = tmp / path.name
    try:
        with Writer(bag, version=8, storage_plugin=StoragePlugin.MCAP) as w:
            w.set_custom_data(BAG_KEY, json.dumps(_meta(plan)))
            conns = {}
            for topic, stamp, msg in messages:
                if topic not in conns:
                    conns[topic] = w.add_connection(topic, msg.__msgtype__, typestore=ts, offered_qos_profiles=[qos])
                w.write(conns[topic], stamp, ts.serialize_cdr(msg, msg.__msgtype__))
        meta = bag / "metadata.yaml"
        meta.write_text(humble_metadata(meta.read_text()))
        for p in [bag, *bag.iterdir()]:
            os.chmod(p, (0o777 if p.is_dir() else 0o666) & ~_umask())
        _put_in_place(bag, path)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    return path
