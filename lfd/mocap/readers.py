"""Readers of motion-capture files (registry kind ``demos``): one file = one trial.

Everything is converted to SI at this boundary (metres, seconds, N, N*m) and what was converted is
recorded in ``MarkerRecording.units_note``. Missing samples become NaN: empty cells, ``nan``, ``inf``
and coordinates beyond |x| > ``faults.MAX_COORD_M`` (1e5 m, implausible: a glitch or a garbage
float), counted in ``units_note``. Wrench samples with a non-finite component or beyond the
plausibility bounds (``faults.MAX_FORCE_N`` 1e4 N, ``faults.MAX_MOMENT_NM`` 1e3 N*m) are dropped and
counted; more than 1 % of them (and > 10) is an error (a corrupt data block or wrong units); no
usable sample left (an all-NaN F/T channel set) means the trial has no wrench (``wrench = None``,
said in ``units_note``). A ground-truth file beside a recording (``<stem>.truth.npz``, written by
the synthetic world or by ``lfd.mocap.writers``) is loaded into ``MarkerRecording.truth``.
Unreadable input raises ``InputError`` naming the file.

C3D (``demos=c3d``, read with ezc3d)
    The header and parameter section are validated in pure Python first (``lfd.mocap.c3dcheck``:
    ezc3d segfaults, hangs or allocates gigabytes on some corrupt parameter sections), then ezc3d
    reads the file in a forked child process bounded in time and address space.
    Labelled POINT data (``POINT:LABELS``, ``LABELS2`` ...), units from ``POINT:UNITS`` (mm, cm, m;
    overridable with ``units``), rate ``POINT:RATE``. Points ezc3d returns as NaN, or with a negative
    residual (the C3D "invalid" flag), are missing. Force/torque from ANALOG channels (already scaled
    by ezc3d): by the configured ``forces`` map {Fx: label, ..., Mz: label}, else by label
    (case-insensitive ``Fx``..``Mz``, also ``Force.Fx1``-style names); ``ANALOG:UNITS`` N / kN and
    N*m / Nmm are converted. Both clocks start at the first point frame:
    t_point = i / POINT:RATE, t_analog = j / ANALOG:RATE. The wrench is taken as expressed in {R}
    (the F/T sensor site); ``wrench_sign`` and ``tare_s`` (subtract the mean of the first seconds)
    adapt a sensor's reading convention to "wrench on {R}".

CSV (``demos=csv``), two layouts, told apart by the first cell (``format: auto``):
    * OptiTrack Motive export: a metadata row ``Format Version,<v>,...,Length Units,Millimeters,...``,
      an optional blank row, then header rows whose first or second cell is ``Type`` (Marker /
      Rigid Body / Rigid Body Marker ...), ``Name``, ``ID``, an unnamed row with Position/Rotation,
      and ``Frame,Time (Seconds),X,Y,Z,...``; then one row per frame, empty cells where a marker was
      occluded. Only ``Marker`` columns with ``Position`` X/Y/Z are read (Rigid Body Marker columns
      are Motive's constraint positions, not measurements). Names ``Asset:Label`` are matched by
      ``Label`` when that is unique. Units from ``Length Units``; Motive is Y-up, so with
      ``up_axis: auto`` positions are rotated to z-up: (x, y, z) -> (x, -z, y).
    * Plain wide CSV: header ``time,<label>_x,<label>_y,<label>_z,...`` (``t`` also accepted for the
      time column, any order of labels), optional ``Fx,Fy,Fz,Mx,My,Mz`` columns on the same clock;
      empty cells or ``nan`` = missing; z-up; units from ``units`` (default m).

NPZ (``demos=npz``)
    Arrays ``t`` (N,), ``labels`` (M,) str, ``markers`` (N, M, 3), optional ``wrench_t`` (K,),
    ``wrench`` (K, 6), ``units`` (str: m / mm / cm, default m), and ``truth_<key>`` arrays
    (or a sibling ``<stem>.truth.npz``).
"""
from __future__ import annotations

import csv
import glob
import io
import logging
from pathlib import Path
from typing import Literal

import numpy as np
from pydantic import Field

from lfd.errors import InputError
from lfd.mocap import faults
from lfd.registry import Params, register
from lfd.types import MarkerRecording

log = logging.getLogger("lfd.mocap")

LENGTH = {"m": 1.0, "meter": 1.0, "meters": 1.0, "metres": 1.0, "mm": 1e-3, "millimeters": 1e-3,
          "millimetres": 1e-3, "cm": 1e-2, "centimeters": 1e-2, "centimetres": 1e-2}
FORCE = {"n": 1.0, "kn": 1e3}
MOMENT = {"nm": 1.0, "n.m": 1.0, "n*m": 1.0, "n-m": 1.0, "n m": 1.0, "nmm": 1e-3, "n.mm": 1e-3, "n*mm": 1e-3, "knm": 1e3}
WRENCH = ("Fx", "Fy", "Fz", "Mx", "My", "Mz")
_Y_UP_TO_Z_UP = np.array([[1.0, 0, 0], [0, 0, -1.0], [0, 1.0, 0]])


def _length_scale(unit: str, where: str) -> float:
    u = unit.strip().lower()
    if u not in LENGTH:
        raise InputError(f"{where}: length unit {unit!r} unknown; expected one of m, cm, mm")
    return LENGTH[u]


def truth_path(path: Path) -> Path:
    return path.with_name(path.name[: -len(path.suffix)] + ".truth.npz") if path.suffix else path.with_name(path.name + ".truth.npz")


def load_truth(path: Path) -> dict[str, np.ndarray]:
    tp = truth_path(Path(path))
    if not tp.exists():
        return {}
    try:
        with np.load(tp, allow_pickle=False) as z:
            return {k: np.asarray(z[k]) for k in z.files}
    except Exception as e:  # noqa: BLE001 - report any reader failure as one line
        raise InputError(f"{tp}: unreadable ground-truth npz ({type(e).__name__}: {e})") from None


def files_for(pattern: str, kind: str) -> list[Path]:
    files = sorted(Path(p) for p in glob.glob(str(Path(pattern).expanduser()), recursive=True))
    files = [f for f in files if f.is_file() and not f.name.endswith(".truth.npz")]
    if not files:
        raise InputError(f"demos.path={pattern!r}: no {kind} files match; expected a glob such as data/demos/*.{kind}")
    return files


# ------------------------------------------------------------------------------------------ C3D
C3D_TIMEOUT_S = 30.0  # ezc3d's wall-clock limit per file: this + 1 s per MB (it reads ~50 MB/s)
C3D_MEMORY = 1 << 30  # ezc3d's extra address space per file: this + 40 x the file size (it uses ~9x)


def _ezc3d_extract(path: str) -> dict:
    """Everything ``read_c3d`` takes from ezc3d, as plain arrays and lists (picklable: it may run in a
    child process)."""
    import ezc3d

    c = ezc3d.c3d(path)
    P = c["parameters"]
    labels = [str(s).strip() for s in _param(P, "POINT", "LABELS", [])]
    i = 2
    while f"LABELS{i}" in P["POINT"]:
        labels += [str(s).strip() for s in _param(P, "POINT", f"LABELS{i}", [])]
        i += 1
    u = list(_param(P, "POINT", "UNITS", []))
    ar = np.asarray(_param(P, "ANALOG", "RATE", [0.0]), float).ravel()
    return {
        "labels": labels,
        "pts": np.asarray(c["data"]["points"], float),
        "res": np.asarray(c["data"]["meta_points"]["residuals"], float),
        "rate": float(np.asarray(_param(P, "POINT", "RATE", [0.0]), float).ravel()[0]),
        "unit": str(u[0]).strip() if u else "",
        "an": np.asarray(c["data"]["analogs"], float),
        "a_labels": [str(s).strip() for s in _param(P, "ANALOG", "LABELS", [])],
        "a_units": [str(s).strip() for s in _param(P, "ANALOG", "UNITS", [])],
        "a_rate": float(ar[0]) if ar.size else 0.0,
    }


def _read_ezc3d(path: Path, layout) -> dict:
    """ezc3d on a file that passed ``check_c3d``, in a bounded child process where fork exists."""
    from lfd.mocap.c3dcheck import ChildFailed, can_fork, run_bounded

    try:
        if can_fork():
            import ezc3d  # noqa: F401 - imported once here, inherited by every child

            return run_bounded(_ezc3d_extract, (str(path),), C3D_TIMEOUT_S + layout.file_size / 1e6,
                               C3D_MEMORY + 40 * layout.file_size)
        return _ezc3d_extract(str(path))
    except ChildFailed as e:
        raise InputError(f"{path}: not a readable C3D file (ezc3d {e}); expected a C3D file ezc3d can read") from None
    except Exception as e:  # noqa: BLE001 - ezc3d raises ValueError/OSError/RuntimeError on bad files
        msg = str(e).splitlines()[0] if str(e) else type(e).__name__
        raise InputError(f"{path}: not a readable C3D file (truncated or corrupt?): {msg}") from None


def read_c3d(path, units: str = "auto", forces: dict[str, str] | None = None, wrench_sign: float = 1.0,
             tare_s: float = 0.0) -> MarkerRecording:
    from lfd.mocap.c3dcheck import check_c3d

    path = Path(path)
    layout = check_c3d(path)  # header + parameter section in pure Python: InputError, never a crash
    d = _read_ezc3d(path, layout)
    labels, pts, res, rate = d["labels"], d["pts"], d["res"], d["rate"]
    an, a_labels, a_units, a_rate = d["an"], d["a_labels"], d["a_units"], d["a_rate"]
    unit_file = d["unit"]
    if pts.ndim != 3 or pts.shape[1] != len(labels):
        raise InputError(f"{path}: POINT data shape {pts.shape} does not match {len(labels)} POINT:LABELS")
    if layout.frames is not None and pts.shape[2] < layout.frames:
        raise InputError(f"{path}: truncated C3D: the header promises {layout.frames} frames, the file holds {pts.shape[2]}")
    if layout.frames is None and layout.frame_bytes:
        held = (layout.file_size - layout.data_offset) // layout.frame_bytes - 512 // layout.frame_bytes  # - padding
        if held > pts.shape[2]:
            raise InputError(f"{path}: long C3D (>= 65535 frames) holding at least {held} frames, ezc3d reads only "
                             f"{pts.shape[2]}; expected a recording of at most 65534 frames (split it)")
    n = pts.shape[2]
    if n < 2:
        raise InputError(f"{path}: {n} point frame(s); expected a recording of at least 2 frames (truncated?)")
    if not rate > 0:
        raise InputError(f"{path}: POINT:RATE={rate}; expected > 0 Hz")
    unit = unit_file if units == "auto" else units
    if not unit:
        raise InputError(f"{path}: POINT:UNITS missing; set demos.units to m, cm or mm")
    scale = _length_scale(unit, f"{path}: POINT:UNITS")
    with np.errstate(over="ignore", invalid="ignore"):
        Y = np.transpose(pts[:3], (2, 1, 0)) * scale  # (N, M, 3)
    bad = res[0].T < 0 if res.size else np.zeros(Y.shape[:2], bool)
    Y[bad] = np.nan
    notes = [f"POINT:UNITS {unit} -> m (x{scale:g})" if scale != 1 else "POINT:UNITS m"]
    if units != "auto" and unit_file and unit_file.lower() != units.lower():
        notes.append(f"file says {unit_file!r}, overridden by demos.units={units}")
    Y = _clean_coordinates(Y, notes)
    t = np.arange(n) / rate

    wrench_t = wrench = None
    cols = _wrench_columns(a_labels, forces, path)
    if cols is not None:
        n_ch = an.shape[1] if an.ndim == 3 else 0
        if max(cols) >= n_ch:
            k = max(cols)
            raise InputError(f"{path}: analog channel {a_labels[k]!r} is number {k + 1} of ANALOG:LABELS but the file "
                             f"holds {n_ch} analog channel(s); expected a label per channel")
        if not a_rate > 0:
            raise InputError(f"{path}: ANALOG:RATE={a_rate}; expected > 0 Hz for the force/torque channels")
        A = an[0][cols].T  # (K, 6)
        fac = []
        for k, ci in enumerate(cols):
            u = (a_units[ci] if ci < len(a_units) else "").strip().lower().replace("·", ".")
            table = FORCE if k < 3 else MOMENT
            if u == "":
                f = 1.0
            elif u in table:
                f = table[u]
            else:
                raise InputError(f"{path}: ANALOG:UNITS of {a_labels[ci]!r} is {u!r}; expected "
                                 f"{'N or kN' if k < 3 else 'N*m or Nmm'}")
            fac.append(f)
        with np.errstate(over="ignore", invalid="ignore"):
            wrench = A * np.asarray(fac) * wrench_sign
        wrench_t = np.arange(A.shape[0]) / a_rate
        if any(f != 1 for f in fac):
            notes.append("ANALOG force/moment units -> N, N*m")
        notes.append(f"wrench from ANALOG {[a_labels[ci] for ci in cols]} at {a_rate:g} Hz")
        wrench_t, wrench = _clean_wrench(wrench_t, wrench, path, notes)
        wrench = _tare(wrench_t, wrench, tare_s)
    return MarkerRecording(trial=path.stem, t=t, labels=labels, markers=Y, wrench_t=wrench_t, wrench=wrench,
                           source=str(path), units_note="; ".join(notes), truth=load_truth(path))


def _clean_coordinates(Y: np.ndarray, notes: list[str]) -> np.ndarray:
    """Non-finite (inf) and implausible coordinates -> NaN (missing), counted in ``notes``."""
    Y, n_nf, n_big = faults.missing_coordinates(Y)
    if n_nf or n_big:
        notes.append(faults.coordinates_note(n_nf, n_big))
    return Y


def _clean_wrench(wrench_t, wrench, path, notes: list[str]):
    """Non-finite / implausible wrench samples dropped; none usable -> (None, None), with a note."""
    wrench_t, wrench, wn = faults.clean_wrench(wrench_t, wrench, str(path))
    notes.extend(wn)
    return wrench_t, wrench


def _param(P, group: str, name: str, default):
    """A C3D parameter's value, or ``default`` when the group or parameter is absent."""
    if group not in P.keys() or name not in P[group].keys():
        return default
    return P[group][name]["value"]


def _wrench_columns(a_labels: list[str], forces: dict[str, str] | None, path) -> list[int] | None:
    if forces:
        missing = [k for k in WRENCH if k not in forces]
        if missing:
            raise InputError(f"demos.forces: components {missing} not mapped; expected all of {list(WRENCH)}")
        idx = []
        for k in WRENCH:
            if forces[k] not in a_labels:
                raise InputError(f"{path}: analog channel {forces[k]!r} (demos.forces.{k}) not in ANALOG:LABELS "
                                 f"{a_labels}")
            idx.append(a_labels.index(forces[k]))
        return idx
    low = [s.lower() for s in a_labels]
    idx = []
    for k in WRENCH:
        kl = k.lower()
        cand = [i for i, s in enumerate(low) if s == kl or s.split(".")[-1].rstrip("0123456789") == kl]
        if len(cand) > 1:
            raise InputError(f"{path}: several analog channels look like {k}: {[a_labels[i] for i in cand]}; "
                             "set demos.forces to choose")
        idx.append(cand[0] if cand else None)
    found = [i for i in idx if i is not None]
    if not found:
        return None
    if len(found) < 6:
        miss = [k for k, i in zip(WRENCH, idx) if i is None]
        raise InputError(f"{path}: force/torque channels incomplete, missing {miss} among ANALOG:LABELS {a_labels}; "
                         "set demos.forces")
    return idx


def _tare(t, w, tare_s: float):
    if tare_s > 0 and w is not None and len(t):
        m = (t <= t[0] + tare_s) & np.isfinite(w).all(1)
        if m.any():
            w = w - w[m].mean(0)
    return w


# ------------------------------------------------------------------------------------------ CSV
def _read_rows(path: Path) -> list[list[str]]:
    try:
        text = path.read_text(encoding="utf-8-sig", errors="strict")
    except UnicodeDecodeError as e:
        raise InputError(f"{path}: not a text CSV file (byte {e.start} is not UTF-8); corrupt?") from None
    except OSError as e:
        raise InputError(f"{path}: cannot read ({e.strerror})") from None
    return list(csv.reader(io.StringIO(text)))


def _to_float(rows: list[list[str]], width: int, first_line: int, path: Path) -> np.ndarray:
    out = np.full((len(rows), width), np.nan)
    for i, r in enumerate(rows):
        if len(r) < width and any(c.strip() for c in r):
            # a short final row is a truncated file; a short row elsewhere is corrupt
            where = "last row" if i == len(rows) - 1 else "row"
            raise InputError(f"{path}: {where} {first_line + i} has {len(r)} of {width} columns (truncated or corrupt file)")
        for j, c in enumerate(r[:width]):
            c = c.strip()
            if c and c.lower() != "nan":
                try:
                    out[i, j] = float(c)
                except ValueError:
                    raise InputError(f"{path}: row {first_line + i}, column {j + 1}: {c!r} is not a number") from None
    return out


def read_csv(path, fmt: str = "auto", units: str = "auto", up_axis: str = "auto") -> MarkerRecording:
    path = Path(path)
    rows = _read_rows(path)
    if not rows or not any(any(c.strip() for c in r) for r in rows):
        raise InputError(f"{path}: empty file; expected a Motive export or a wide CSV with a header")
    first = rows[0][0].strip() if rows[0] else ""
    if fmt == "auto":
        fmt = "motive" if first.lower().startswith("format version") else "wide"
    if fmt == "motive":
        return _read_motive(path, rows, units, up_axis)
    return _read_wide(path, rows, units, up_axis)


def _read_motive(path: Path, rows, units: str, up_axis: str) -> MarkerRecording:
    meta_row = rows[0]
    meta = {meta_row[i].strip(): meta_row[i + 1].strip() for i in range(0, len(meta_row) - 1, 2)}
    hdr = {}
    frame_row = None
    for i, r in enumerate(rows[:20]):
        cells = [c.strip() for c in r]
        for key in ("Type", "Name", "ID"):
            if len(cells) > 1 and key in cells[:2]:
                hdr[key] = cells
        if cells and cells[0] == "Frame":
            frame_row = i
            break
    if frame_row is None or "Type" not in hdr or "Name" not in hdr:
        raise InputError(f"{path}: Motive CSV header incomplete (need Type, Name rows and a 'Frame,Time (Seconds),...' row)")
    axes = [c.strip().upper() for c in rows[frame_row]]
    cat = [c.strip() for c in rows[frame_row - 1]] if frame_row >= 1 else []
    types, names = hdr["Type"], hdr["Name"]
    width = len(axes)
    cols: dict[str, dict[str, int]] = {}
    for j in range(2, width):
        typ = types[j] if j < len(types) else ""
        if typ != "Marker":
            continue
        if j < len(cat) and cat[j] and cat[j] != "Position":
            continue
        ax = axes[j]
        if ax in ("X", "Y", "Z"):
            cols.setdefault(names[j], {})[ax] = j
    cols = {k: v for k, v in cols.items() if len(v) == 3}
    if not cols:
        raise InputError(f"{path}: no labelled Marker position columns in the Motive export")
    # "Asset:Label" -> "Label" when unambiguous
    short = [k.split(":")[-1] for k in cols]
    labels = [s if short.count(s) == 1 else k for k, s in zip(cols, short)]
    data = _to_float(rows[frame_row + 1:], width, frame_row + 2, path)
    data = data[~np.all(np.isnan(data), axis=1)]
    if data.shape[0] < 2:
        raise InputError(f"{path}: {data.shape[0]} data row(s); expected at least 2 frames (truncated?)")
    t = data[:, 1]
    Y = np.stack([data[:, [c["X"], c["Y"], c["Z"]]] for c in cols.values()], 1)
    unit = meta.get("Length Units", "") if units == "auto" else units
    unit = unit or "m"
    scale = _length_scale(unit, f"{path}: Length Units")
    notes = [f"Motive Length Units {unit} -> m (x{scale:g})" if scale != 1 else "Motive Length Units m"]
    _check_time(t, path)
    Y = _clean_coordinates(Y * scale, notes)  # in metres, before the rotation (0 * inf would be NaN)
    if up_axis in ("auto", "y"):
        Y = Y @ _Y_UP_TO_Z_UP.T
        notes.append("Motive Y-up -> z-up: (x, y, z) -> (x, -z, y)")
    return MarkerRecording(trial=path.stem, t=t, labels=labels, markers=Y, source=str(path),
                           units_note="; ".join(notes), truth=load_truth(path))


def _read_wide(path: Path, rows, units: str, up_axis: str) -> MarkerRecording:
    head = [c.strip() for c in rows[0]]
    tcol = next((j for j, h in enumerate(head) if h.lower() in ("time", "t", "time (seconds)", "time_s")), None)
    if tcol is None:
        raise InputError(f"{path}: wide CSV header {head[:4]}...: no time column; expected 'time,<label>_x,<label>_y,<label>_z,...'")
    cols: dict[str, dict[str, int]] = {}
    wcols: dict[str, int] = {}
    for j, h in enumerate(head):
        if j == tcol or not h:
            continue
        if h in WRENCH:
            wcols[h] = j
            continue
        base, _, ax = h.rpartition("_")
        if not base or ax.lower() not in ("x", "y", "z"):
            raise InputError(f"{path}: column {h!r} is neither <label>_x/_y/_z nor one of {list(WRENCH)}")
        cols.setdefault(base, {})[ax.lower()] = j
    incomplete = [k for k, v in cols.items() if len(v) != 3]
    if incomplete:
        raise InputError(f"{path}: marker(s) {incomplete} lack one of the _x/_y/_z columns")
    if not cols:
        raise InputError(f"{path}: no marker columns; expected '<label>_x,<label>_y,<label>_z'")
    data = _to_float(rows[1:], len(head), 2, path)
    data = data[~np.all(np.isnan(data), axis=1)]
    if data.shape[0] < 2:
        raise InputError(f"{path}: {data.shape[0]} data row(s); expected at least 2 frames (truncated?)")
    t = data[:, tcol]
    Y = np.stack([data[:, [c["x"], c["y"], c["z"]]] for c in cols.values()], 1)
    unit = "m" if units == "auto" else units
    scale = _length_scale(unit, f"{path}: demos.units")
    Y = Y * scale
    notes = [f"wide CSV units {unit} -> m (x{scale:g})" if scale != 1 else "wide CSV units m"]
    _check_time(t, path)
    Y = _clean_coordinates(Y, notes)
    if up_axis == "y":
        Y = Y @ _Y_UP_TO_Z_UP.T
        notes.append("Y-up -> z-up: (x, y, z) -> (x, -z, y)")
    wrench_t = wrench = None
    if wcols:
        if len(wcols) != 6:
            raise InputError(f"{path}: wrench columns {sorted(wcols)} incomplete; expected all of {list(WRENCH)}")
        wrench_t, wrench = _clean_wrench(t, data[:, [wcols[k] for k in WRENCH]], path, notes)
    return MarkerRecording(trial=path.stem, t=t, labels=list(cols), markers=Y, wrench_t=wrench_t, wrench=wrench,
                           source=str(path), units_note="; ".join(notes), truth=load_truth(path))


# ------------------------------------------------------------------------------------------ NPZ
def read_npz(path) -> MarkerRecording:
    path = Path(path)
    try:
        with np.load(path, allow_pickle=False) as z:
            d = {k: np.asarray(z[k]) for k in z.files}
    except Exception as e:  # noqa: BLE001
        raise InputError(f"{path}: not a readable npz file (truncated or corrupt?): {type(e).__name__}") from None
    missing = [k for k in ("t", "labels", "markers") if k not in d]
    if missing:
        raise InputError(f"{path}: npz lacks {missing}; expected arrays t (N,), labels (M,), markers (N, M, 3)")
    unit = str(d.get("units", np.array("m")))
    scale = _length_scale(unit, f"{path}: units")
    Y = _npz_float(d, "markers", path)
    if Y.ndim != 3 or Y.shape[-1] != 3:
        raise InputError(f"{path}: markers shape {Y.shape}; expected (N, M, 3)")
    truth = {k[len("truth_"):]: v for k, v in d.items() if k.startswith("truth_")} or load_truth(path)
    notes = [f"npz units {unit} -> m (x{scale:g})" if scale != 1 else "npz units m"]
    t = _npz_float(d, "t", path)
    _check_time(t, path)
    with np.errstate(over="ignore", invalid="ignore"):
        Y = _clean_coordinates(Y * scale, notes)
    wrench_t = _npz_float(d, "wrench_t", path) if "wrench_t" in d else None
    wrench = _npz_float(d, "wrench", path) if "wrench" in d else None
    if (wrench is None) != (wrench_t is None):
        raise InputError(f"{path}: npz has {'wrench' if wrench is not None else 'wrench_t'} without "
                         f"{'wrench_t' if wrench is not None else 'wrench'}; expected both or neither")
    wrench_t, wrench = _clean_wrench(wrench_t, wrench, path, notes)
    return MarkerRecording(
        trial=path.stem, t=t, labels=[str(s) for s in d["labels"]], markers=Y,
        wrench_t=wrench_t, wrench=wrench, source=str(path), units_note="; ".join(notes), truth=truth,
    )


def _npz_float(d: dict, key: str, path) -> np.ndarray:
    a = d[key]
    if a.dtype.kind not in "biuf":  # text, objects, complex: not coordinates
        raise InputError(f"{path}: npz array {key!r} has dtype {a.dtype}; expected numbers (float)")
    return np.asarray(a, float)


def _check_time(t: np.ndarray, path) -> None:
    bad = ~np.isfinite(t)
    if bad.any():
        raise InputError(f"{path}: {int(bad.sum())} non-finite time value(s) (first: {t[bad][0]!r}); expected finite times in s")


# ------------------------------------------------------------------------------------------ registered
class FileDemosParams(Params):
    path: str = Field(..., description="glob of the recordings, one trial per file")


class C3dParams(FileDemosParams):
    path: str = "data/demos/*.c3d"
    units: Literal["auto", "m", "cm", "mm"] = Field("auto", description="auto: POINT:UNITS")
    forces: dict[str, str] | None = Field(None, description="{Fx: analog label, ..., Mz: label}; null: by label")
    wrench_sign: Literal[1, -1] = Field(1, description="-1 if the sensor reports the reaction")
    tare_s: float = Field(0.0, ge=0, description="subtract the mean wrench of the first seconds (0: off)")


class CsvParams(FileDemosParams):
    path: str = "data/demos/*.csv"
    format: Literal["auto", "motive", "wide"] = Field("auto", description="auto: told apart by the first cell; motive (OptiTrack export) | wide (time,<label>_x,...)")
    units: Literal["auto", "m", "cm", "mm"] = Field("auto", description="auto: Motive's Length Units, wide CSV m")
    up_axis: Literal["auto", "y", "z"] = Field("auto", description="auto: y for Motive, z for wide CSV")


class NpzParams(FileDemosParams):
    path: str = "data/demos/*.npz"


class _FileDemos:
    kind = ""

    def __init__(self, params):
        self.params = params

    def read(self, path: Path) -> MarkerRecording:
        raise NotImplementedError

    def recordings(self, progress=None) -> list[MarkerRecording]:
        files = files_for(self.params.path, self.kind)
        it = progress(files, desc=f"read {self.kind}") if progress else files
        recs = [self.read(f) for f in it]
        names = [r.trial for r in recs]
        dup = sorted({n for n in names if names.count(n) > 1})
        if dup:  # same stem in different folders: qualify with the parent folder
            for r in recs:
                if r.trial in dup:
                    r.trial = f"{Path(r.source).parent.name}/{r.trial}"
        return recs

    def __call__(self, ctx):
        import time

        from lfd.stage import StageResult

        t0 = time.perf_counter()
        recs = self.recordings(getattr(ctx, "progress", None))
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
