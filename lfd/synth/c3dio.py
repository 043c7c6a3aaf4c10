"""C3D files of the synthetic recordings (written with ezc3d), and a small reader for the cache.

File layout (one trial per file):
- POINT: the markers in {W}, in mm (POINT:UNITS "mm", float storage, POINT:SCALE -1), one label per
  marker, POINT:RATE = mocap rate. A marker not seen in a frame is stored invalid (residual -1).
- ANALOG: six channels Fx Fy Fz Mx My Mz, the way force plates store them: ANALOG:UNITS
  N N N Nmm Nmm Nmm, ANALOG:RATE = F/T rate (an integer multiple of POINT:RATE), scale 1, offset 0.
  The values are the wrench the box puts on the receptacle, in {R} about the {R} origin (the F/T
  site), tared before the trial.
- FORCE_PLATFORM: one type-2 platform (channels 1-6) whose CORNERS are the receptacle's rim in
  {W} (mm; corner 1 at +x+y, then -x+y, -x-y, +x-y of {R}, so the plate axes are {R}'s) and whose
  ORIGIN is 0 (the moments are about the sensor site).
- MANUFACTURER: COMPANY "lfd", SOFTWARE "lfd.synth (synthetic world)".
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from lfd.errors import InputError
from lfd.types import MarkerRecording

ANALOG_LABELS = ("Fx", "Fy", "Fz", "Mx", "My", "Mz")
ANALOG_UNITS = ("N", "N", "N", "Nmm", "Nmm", "Nmm")


def write_c3d(path: str | Path, rec: MarkerRecording, *, corners_W: np.ndarray | None = None) -> Path:
    """Write one recording (SI in memory) as a C3D file (mm, N, N*mm)."""
    import ezc3d

    path = Path(path)
    n, M, _ = rec.markers.shape
    rate = 1.0 / float(np.median(np.diff(rec.t))) if n > 1 else 1.0
    rate = float(np.round(rate, 6))
    c = ezc3d.c3d()
    P = c["parameters"]
    P["POINT"]["RATE"]["value"] = [rate]
    P["POINT"]["LABELS"]["value"] = tuple(rec.labels)
    P["POINT"]["DESCRIPTIONS"]["value"] = tuple(f"marker {lab} in the mocap world W" for lab in rec.labels)
    P["POINT"]["UNITS"]["value"] = ["mm"]
    pts = np.ones((4, M, n))
    pts[:3] = np.transpose(rec.markers * 1000.0, (2, 1, 0))
    c["data"]["points"] = pts
    if rec.wrench is not None:
        K = len(rec.wrench)
        ft_rate = float(np.round(1.0 / float(np.median(np.diff(rec.wrench_t))), 6))
        ratio = ft_rate / rate
        if abs(ratio - round(ratio)) > 1e-6 or K != n * round(ratio):
            raise InputError(
                f"{path}: analog rate {ft_rate} Hz with {K} samples does not fit {n} frames at {rate} Hz; "
                "expected an integer number of analog samples per frame"
            )
        P["ANALOG"]["RATE"]["value"] = [ft_rate]
        P["ANALOG"]["LABELS"]["value"] = ANALOG_LABELS
        P["ANALOG"]["DESCRIPTIONS"]["value"] = tuple(
            f"{lab} on the receptacle by the box, in R (F/T site), tared" for lab in ANALOG_LABELS
        )
        P["ANALOG"]["UNITS"]["value"] = ANALOG_UNITS
        P["ANALOG"]["SCALE"]["value"] = [1.0] * 6
        P["ANALOG"]["OFFSET"]["value"] = [0] * 6
        P["ANALOG"]["GEN_SCALE"]["value"] = [1.0]
        a = rec.wrench.astype(float).copy()
        a[:, 3:] *= 1000.0  # N*m -> N*mm
        c["data"]["analogs"] = a.T[None]
        if corners_W is not None:
            fp = P["FORCE_PLATFORM"]
            fp["USED"]["value"] = np.array([1])
            fp["TYPE"]["value"] = np.array([2])
            fp["ZERO"]["value"] = np.array([1, 0])
            fp["CORNERS"]["value"] = (np.asarray(corners_W, float).T * 1000.0)[:, :, None]
            fp["ORIGIN"]["value"] = np.zeros((3, 1))
            fp["CHANNEL"]["value"] = np.arange(1, 7)[:, None]
    c.add_parameter("MANUFACTURER", "COMPANY", ["lfd"])
    c.add_parameter("MANUFACTURER", "SOFTWARE", ["lfd.synth (synthetic world)"])
    c.add_parameter("TRIAL", "NAME", [rec.trial])
    path.parent.mkdir(parents=True, exist_ok=True)
    c.write(str(path))
    return path


_LENGTH = {"mm": 1e-3, "m": 1.0, "cm": 1e-2}
_FORCE = {"N": 1.0}
_MOMENT = {"Nmm": 1e-3, "N.mm": 1e-3, "N*mm": 1e-3, "Nm": 1.0, "N.m": 1.0, "N*m": 1.0}


def read_c3d(path: str | Path, trial: str | None = None) -> MarkerRecording:
    """Read a C3D written by :func:`write_c3d` (or alike) into SI units: markers in m, wrench N and N*m."""
    import ezc3d

    path = Path(path)
    if not path.is_file():
        raise InputError(f"{path}: file not found; expected a C3D file")
    try:
        c = ezc3d.c3d(str(path))
    except Exception as e:  # ezc3d raises plain RuntimeErrors
        raise InputError(f"{path}: not a readable C3D file ({e}); expected a C3D file") from None
    P = c["parameters"]
    rate = float(P["POINT"]["RATE"]["value"][0])
    labels = [str(s).strip() for s in P["POINT"]["LABELS"]["value"]]
    unit = str(P["POINT"].get("UNITS", {"value": ["mm"]})["value"][0]).strip()
    if unit not in _LENGTH:
        raise InputError(f"{path}: POINT:UNITS={unit!r}; expected one of {', '.join(_LENGTH)}")
    pts = c["data"]["points"]  # (4, M, n)
    markers = np.transpose(pts[:3], (2, 1, 0)).astype(float) * _LENGTH[unit]
    res = c["data"]["meta_points"]["residuals"][0].T  # (n, M)
    markers[res < 0] = np.nan
    n = markers.shape[0]
    t = np.arange(n) / rate
    wrench = wt = None
    an = c["data"]["analogs"]
    if an.size:
        alabels = [str(s).strip() for s in P["ANALOG"]["LABELS"]["value"]]
        aunits = [str(s).strip() for s in P["ANALOG"]["UNITS"]["value"]]
        missing = [lab for lab in ANALOG_LABELS if lab not in alabels]
        if missing:
            raise InputError(f"{path}: ANALOG:LABELS lacks {', '.join(missing)}; expected Fx Fy Fz Mx My Mz")
        arate = float(P["ANALOG"]["RATE"]["value"][0])
        data = an[0].T.astype(float)  # (K, channels)
        cols = []
        for lab in ANALOG_LABELS:
            i = alabels.index(lab)
            u = aunits[i] if i < len(aunits) else ""
            table = _FORCE if lab.startswith("F") else _MOMENT
            if u not in table:
                raise InputError(f"{path}: ANALOG:UNITS of {lab} is {u!r}; expected one of {', '.join(table)}")
            cols.append(data[:, i] * table[u])
        wrench = np.stack(cols, 1)
        wt = np.arange(len(wrench)) / arate
    return MarkerRecording(
        trial=trial or path.stem,
        t=t,
        labels=labels,
        markers=markers,
        wrench_t=wt,
        wrench=wrench,
        source=str(path),
        units_note=f"POINT:UNITS {unit} -> m; ANALOG moments {aunits[3] if an.size else '-'} -> N*m",
    )
