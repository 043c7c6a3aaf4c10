"""CSV recordings (``demos=csv``): OptiTrack Motive exports and plain wide CSV (see the package docstring)."""

from __future__ import annotations

import csv
import io
from pathlib import Path

import numpy as np

from lfd.errors import InputError
from lfd.mocap.readers.common import (
    WRENCH,
    Y_UP_TO_Z_UP,
    check_time,
    clean_coordinates,
    clean_wrench,
    length_scale,
    load_truth,
)
from lfd.types import MarkerRecording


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
            raise InputError(
                f"{path}: {where} {first_line + i} has {len(r)} of {width} columns (truncated or corrupt file)"
            )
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
        raise InputError(
            f"{path}: Motive CSV header incomplete (need Type, Name rows and a 'Frame,Time (Seconds),...' row)"
        )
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
    data = _to_float(rows[frame_row + 1 :], width, frame_row + 2, path)
    data = data[~np.all(np.isnan(data), axis=1)]
    if data.shape[0] < 2:
        raise InputError(f"{path}: {data.shape[0]} data row(s); expected at least 2 frames (truncated?)")
    t = data[:, 1]
    Y = np.stack([data[:, [c["X"], c["Y"], c["Z"]]] for c in cols.values()], 1)
    unit = meta.get("Length Units", "") if units == "auto" else units
    unit = unit or "m"
    scale = length_scale(unit, f"{path}: Length Units")
    notes = [f"Motive Length Units {unit} -> m (x{scale:g})" if scale != 1 else "Motive Length Units m"]
    check_time(t, path)
    Y = clean_coordinates(Y * scale, notes)  # in metres, before the rotation (0 * inf would be NaN)
    if up_axis in ("auto", "y"):
        Y = Y @ Y_UP_TO_Z_UP.T
        notes.append("Motive Y-up -> z-up: (x, y, z) -> (x, -z, y)")
    return MarkerRecording(
        trial=path.stem,
        t=t,
        labels=labels,
        markers=Y,
        source=str(path),
        units_note="; ".join(notes),
        truth=load_truth(path),
    )


def _read_wide(path: Path, rows, units: str, up_axis: str) -> MarkerRecording:
    head = [c.strip() for c in rows[0]]
    tcol = next((j for j, h in enumerate(head) if h.lower() in ("time", "t", "time (seconds)", "time_s")), None)
    if tcol is None:
        raise InputError(
            f"{path}: wide CSV header {head[:4]}...: no time column; expected 'time,<label>_x,<label>_y,<label>_z,...'"
        )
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
    scale = length_scale(unit, f"{path}: demos.units")
    Y = Y * scale
    notes = [f"wide CSV units {unit} -> m (x{scale:g})" if scale != 1 else "wide CSV units m"]
    check_time(t, path)
    Y = clean_coordinates(Y, notes)
    if up_axis == "y":
        Y = Y @ Y_UP_TO_Z_UP.T
        notes.append("Y-up -> z-up: (x, y, z) -> (x, -z, y)")
    wrench_t = wrench = None
    if wcols:
        if len(wcols) != 6:
            raise InputError(f"{path}: wrench columns {sorted(wcols)} incomplete; expected all of {list(WRENCH)}")
        wrench_t, wrench = clean_wrench(t, data[:, [wcols[k] for k in WRENCH]], path, notes)
    return MarkerRecording(
        trial=path.stem,
        t=t,
        labels=list(cols),
        markers=Y,
        wrench_t=wrench_t,
        wrench=wrench,
        source=str(path),
        units_note="; ".join(notes),
        truth=load_truth(path),
    )
