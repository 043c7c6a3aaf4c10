"""The registered ``demos`` sources that read recordings from files: c3d | csv | npz | rosbag (one trial per
file or bag)."""

from __future__ import annotations

import time
from pathlib import Path
from typing import Literal

from pydantic import Field

from lfd.errors import InputError
from lfd.mocap.clock import check_clock
from lfd.mocap.readers.c3d import c3d_span, read_c3d
from lfd.mocap.readers.common import files_for
from lfd.mocap.readers.csv_export import csv_span, read_csv
from lfd.mocap.readers.npz import npz_span, read_npz
from lfd.mocap.readers.rosbag import DISTROS, RosbagReader, bag_folders, rosbag_span
from lfd.registry import Params, register
from lfd.stage import StageResult
from lfd.types import MarkerRecording
from lfd.world.markers import MarkersConfig


class FileDemosParams(Params):
    path: str = Field(..., description="glob of the recordings, one trial per file")
    duration_s: tuple[float, float] = Field(
        (1.0, 3600.0),
        description="plausible trial duration [min, max], s (outside: a wrong clock unit or rate, refused)",
    )
    rate_hz: tuple[float, float] = Field((10.0, 10000.0), description="plausible marker frame rate [min, max], Hz")

    def _span(self, path: Path) -> float | None:
        """One recording's duration, s, read cheaply (header, first and last rows); None: unknown."""
        return None

    def recorded_span(self) -> tuple[int, float] | None:
        """(trials, the shortest trial's duration s: the demonstrations' common one) from the files, before
        they are read (the memory pre-flight, ``lfd.limits``); None when no file tells."""
        try:
            files = self._files()
        except InputError:
            return None  # the demos stage names the glob
        spans = [s for f in files if (s := self._span(f)) is not None]
        return (len(files), min(spans)) if spans else None

    def _files(self) -> list[Path]:
        return files_for(self.path, "recording")


class C3dParams(FileDemosParams):
    path: str = "data/demos/*.c3d"
    units: Literal["auto", "m", "cm", "mm"] = Field("auto", description="auto: POINT:UNITS")
    forces: dict[str, str] | None = Field(None, description="{Fx: analog label, ..., Mz: label}; null: by label")
    wrench_sign: Literal[1, -1] = Field(1, description="-1 if the sensor reports the reaction")
    tare_s: float = Field(0.0, ge=0, description="subtract the mean wrench of the first seconds (0: off)")

    def _span(self, path):
        return c3d_span(path)


class CsvParams(FileDemosParams):
    path: str = "data/demos/*.csv"
    format: Literal["auto", "motive", "wide"] = "auto"
    units: Literal["auto", "m", "cm", "mm"] = Field("auto", description="auto: Motive's Length Units, wide CSV m")
    up_axis: Literal["auto", "y", "z"] = Field("auto", description="auto: y for Motive, z for wide CSV")

    def _span(self, path):
        return csv_span(path)


class NpzParams(FileDemosParams):
    path: str = "data/demos/*.npz"

    def _span(self, path):
        return npz_span(path)


class RosbagTopics(Params):
    markers: str | None = Field(
        None,
        description="visualization_msgs/msg/MarkerArray topic (labelled markers); "
        "null: rigid-body poses from gripper/receptacle/fingers",
    )
    gripper: str = Field("/mocap/gripper/pose", description="gripper pose: PoseStamped, TransformStamped or TFMessage")
    gripper_frame: str = Field("gripper", description="child_frame_id of the gripper (TransformStamped / TFMessage)")
    receptacle: str = Field("/mocap/receptacle/pose", description="receptacle pose, same types as gripper")
    receptacle_frame: str = Field("receptacle", description="child_frame_id of the receptacle")
    fingers: str = Field("/gripper/joint_states", description="sensor_msgs/msg/JointState with the finger distance")
    finger_joint: str = Field("finger_distance", description="the joint whose position is the finger distance, m")
    wrench: str | None = Field("/ft_sensor/wrench", description="geometry_msgs/msg/WrenchStamped on {R}; null: no F/T")


class RosbagParams(FileDemosParams):
    path: str = Field("data/bags/*", description="glob of rosbag2 folders (or of a file inside one), one trial per bag")
    topics: RosbagTopics = Field(default_factory=RosbagTopics, description="which topic carries what")
    marker_label: Literal["text", "ns", "id", "ns_id"] = Field(
        "text", description="a MarkerArray marker's label: its text, ns, id, or ns/id"
    )
    ros_distro: Literal[DISTROS] = Field("humble", description="message types for bags without embedded definitions")
    wrench_sign: Literal[1, -1] = Field(1, description="-1 if the sensor reports the reaction")
    tare_s: float = Field(0.0, ge=0, description="subtract the mean wrench of the first seconds (0: off)")

    def _files(self):
        return bag_folders(self.path)

    def _span(self, path):
        return rosbag_span(path)


class _FileDemos:
    kind = ""

    def __init__(self, params):
        self.params = params

    def read(self, path: Path) -> MarkerRecording:
        raise NotImplementedError

    def inputs(self) -> list[Path]:
        return files_for(self.params.path, self.kind)

    def recordings(self, progress=None) -> list[MarkerRecording]:
        files = self.inputs()
        it = progress(files, desc=f"read {self.kind}") if progress else files
        recs = [check_clock(self.read(f), self.params.duration_s, self.params.rate_hz) for f in it]
        names = [r.trial for r in recs]
        dup = sorted({n for n in names if names.count(n) > 1})
        if dup:  # same stem in different folders: qualify with the parent folder
            for r in recs:
                if r.trial in dup:
                    r.trial = f"{Path(r.source).parent.name}/{r.trial}"
        return recs

    def __call__(self, ctx):
        t0 = time.perf_counter()
        recs = self.recordings(ctx.progress)
        summary = {
            "name": self.kind,
            "path": self.params.path,
            "trials": len(recs),
            "files": [r.source for r in recs],
            "frames": [int(r.t.size) for r in recs],
            "duration_s": [float(r.t[-1] - r.t[0]) for r in recs],
            "markers": sorted({lab for r in recs for lab in r.labels}),
            "wrench": [r.wrench is not None for r in recs],
            "truth": [bool(r.truth) for r in recs],
            "units_note": [r.units_note for r in recs],
            "seconds": time.perf_counter() - t0,
        }
        return StageResult(artefacts={"recordings": recs}, summary=summary)


@register("demos", "c3d", params=C3dParams)
class C3dDemos(_FileDemos):
    kind = "c3d"

    def read(self, path):
        p = self.params
        return read_c3d(path, p.units, p.forces, float(p.wrench_sign), p.tare_s)


@register("demos", "csv", params=CsvParams)
class CsvDemos(_FileDemos):
    kind = "csv"

    def read(self, path):
        p = self.params
        return read_csv(path, p.format, p.units, p.up_axis)


@register("demos", "npz", params=NpzParams)
class NpzDemos(_FileDemos):
    kind = "npz"

    def read(self, path):
        return read_npz(path)


@register("demos", "rosbag", params=RosbagParams)
class RosbagDemos(_FileDemos):
    kind = "rosbag"
    markers = MarkersConfig()  # rigid-body bags: virtual markers at this layout (the run's, see __call__)

    def inputs(self):
        return bag_folders(self.params.path)

    def read(self, path):
        return RosbagReader(self.params, self.markers).read(path)

    def __call__(self, ctx):
        self.markers = ctx.cfg.markers
        return super().__call__(ctx)
