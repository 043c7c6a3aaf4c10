"""Writers of the formats ``lfd.mocap.readers`` accepts (for tests, examples and the synthetic world).

Each writes one ``MarkerRecording``; ``write_truth`` puts its ground truth beside it as
``<stem>.truth.npz``, which every reader loads into ``MarkerRecording.truth``.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from lfd.mocap.readers.common import WRENCH, truth_path
from lfd.types import MarkerRecording

_UNIT = {"m": 1.0, "mm": 1e3, "cm": 1e2}
_MOTIVE_UNIT = {"m": "Meters", "mm": "Millimeters", "cm": "Centimeters"}


def write_truth(rec: MarkerRecording, path) -> Path | None:
    if not rec.truth:
        return None
    tp = truth_path(Path(path))
    np.savez(tp, **{k: np.asarray(v) for k, v in rec.truth.items()})
    return tp


def write_c3d(
    rec: MarkerRecording, path, units: str = "mm", analog_labels=WRENCH, moment_unit: str = "Nmm", truth: bool = True
) -> Path:
    """C3D with POINT data in ``units`` and, if the recording has a wrench, six ANALOG channels.

    The analog clock must be an integer multiple of the point clock (C3D's constraint): the wrench
    is resampled onto ``k`` samples per point frame, k = round(wrench rate / point rate).
    """
    import ezc3d

    path = Path(path)
    rate = (len(rec.t) - 1) / (rec.t[-1] - rec.t[0])
    c = ezc3d.c3d()
    c["parameters"]["POINT"]["RATE"]["value"] = [rate]
    c["parameters"]["POINT"]["LABELS"]["value"] = list(rec.labels)
    pts = np.ones((4, len(rec.labels), len(rec.t)))
    pts[:3] = np.transpose(rec.markers * _UNIT[units], (2, 1, 0))
    c["data"]["points"] = pts
    res = np.where(np.isfinite(rec.markers).all(-1).T, 0.0, -1.0)[None]
    c["data"]["meta_points"]["residuals"] = res
    if rec.wrench is not None and rec.wrench_t is not None and len(rec.wrench_t) > 1:
        w_rate = (len(rec.wrench_t) - 1) / (rec.wrench_t[-1] - rec.wrench_t[0])
        k = max(1, int(round(w_rate / rate)))
        ta = rec.t[0] + np.arange(len(rec.t) * k) / (rate * k)
        W = np.stack([np.interp(ta, rec.wrench_t, rec.wrench[:, i]) for i in range(6)], 0)
        mf = 1e3 if moment_unit.lower() == "nmm" else 1.0
        W[3:] *= mf
        c["parameters"]["ANALOG"]["RATE"]["value"] = [rate * k]
        c["parameters"]["ANALOG"]["LABELS"]["value"] = list(analog_labels)
        c["data"]["analogs"] = W[None]
        c.add_parameter("ANALOG", "UNITS", ["N"] * 3 + [moment_unit] * 3)
    c.add_parameter("POINT", "UNITS", [units])
    c.write(str(path))
    if truth:
        write_truth(rec, path)
    return path


def write_wide_csv(rec: MarkerRecording, path, units: str = "m", truth: bool = True) -> Path:
    """``time,<label>_x,<label>_y,<label>_z,...`` (+ Fx..Mz on the marker clock if a wrench exists)."""
    path = Path(path)
    head = ["time"] + [f"{lab}_{a}" for lab in rec.labels for a in "xyz"]
    cols = [rec.t[:, None], (rec.markers * _UNIT[units]).reshape(len(rec.t), -1)]
    if rec.wrench is not None and rec.wrench_t is not None:
        head += list(WRENCH)
        cols.append(np.stack([np.interp(rec.t, rec.wrench_t, rec.wrench[:, i]) for i in range(6)], 1))
    data = np.concatenate(cols, 1)
    lines = [",".join(head)] + [",".join("" if not np.isfinite(v) else f"{v:.9g}" for v in row) for row in data]
    path.write_text("\n".join(lines) + "\n")
    if truth:
        write_truth(rec, path)
    return path


def write_motive_csv(rec: MarkerRecording, path, units: str = "mm", truth: bool = True, asset: str = "Gripper") -> Path:
    """An OptiTrack-Motive-style export (format 1.23, Y-up, markers named ``<asset>:<label>``)."""
    path = Path(path)
    rate = (len(rec.t) - 1) / (rec.t[-1] - rec.t[0])
    meta = [
        "Format Version",
        "1.23",
        "Take Name",
        rec.trial,
        "Capture Frame Rate",
        f"{rate:.6f}",
        "Export Frame Rate",
        f"{rate:.6f}",
        "Total Exported Frames",
        str(len(rec.t)),
        "Rotation Type",
        "Quaternion",
        "Length Units",
        _MOTIVE_UNIT[units],
        "Coordinate Space",
        "Global",
    ]
    M = len(rec.labels)
    typ = ["", "Type"] + ["Marker"] * (3 * M)
    name = ["", "Name"] + [f"{asset}:{lab}" for lab in rec.labels for _ in range(3)]
    ids = ["", "ID"] + [f"{i:08X}" for i in range(M) for _ in range(3)]
    cat = ["", ""] + ["Position"] * (3 * M)
    axes = ["Frame", "Time (Seconds)"] + ["X", "Y", "Z"] * M
    # z-up {W} -> Motive's Y-up: (x, y, z) -> (x, z, -y)
    P = rec.markers[..., [0, 2, 1]] * np.array([1.0, 1.0, -1.0]) * _UNIT[units]
    rows = [",".join(meta), "", ",".join(typ), ",".join(name), ",".join(ids), ",".join(cat), ",".join(axes)]
    flat = P.reshape(len(rec.t), -1)
    for i, (t, row) in enumerate(zip(rec.t, flat)):
        rows.append(",".join([str(i), f"{t:.6f}"] + ["" if not np.isfinite(v) else f"{v:.6f}" for v in row]))
    path.write_text("\n".join(rows) + "\n")
    if truth:
        write_truth(rec, path)
    return path


def write_npz(rec: MarkerRecording, path, units: str = "m") -> Path:
    path = Path(path)
    d = {"t": rec.t, "labels": np.array(rec.labels), "markers": rec.markers * _UNIT[units], "units": np.array(units)}
    if rec.wrench is not None:
        d["wrench_t"], d["wrench"] = rec.wrench_t, rec.wrench
    d.update({f"truth_{k}": np.asarray(v) for k, v in rec.truth.items()})
    np.savez(path, **d)
    return path
