"""CSV recordings (``demos=csv``): OptiTrack Motive exports and plain wide CSV (see the package docstring)."""

from __future__ import annotations

import csv
import itertools
import os
from pathlib import Path

import numpy as np

from lfd.errors import InputError
from lfd.limits import check_fits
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

# rows converted to floats at a time: the strings of one chunk are held, never those of the whole file
CHUNK_ROWS = 2048
HEADER_ROWS = 20  # a Motive export's header rows lie within the first 20


def _line_count(path: Path) -> int:
    """An upper bound on the file's CSV rows (its lines), counted without holding the file."""
    n = 1
    with open(path, "rb") as f:
        while chunk := f.read(1 << 20):
            n += chunk.count(b"\n")
    return n


def read_csv(path, fmt: str = "auto", units: str = "auto", up_axis: str = "auto") -> MarkerRecording:
    """The recording in ``path``; its rows are streamed into one float64 array whose size (the file's line
    count x the header's columns) is checked against the memory available before it is allocated."""
    path = Path(path)
    rows = None
    try:
        n_lines = _line_count(path)
        with open(path, encoding="utf-8-sig", errors="strict", newline="") as f:
            rows = csv.reader(f)
            head = list(itertools.islice(rows, HEADER_ROWS))
            if not any(any(c.strip() for c in r) for r in itertools.chain(head, rows)):
                raise InputError(f"{path}: empty file; expected a Motive export or a wide CSV with a header")
            first = head[0][0].strip() if head[0] else ""
            if fmt == "auto":
                fmt = "motive" if first.lower().startswith("format version") else "wide"
            if fmt == "motive":
                return _read_motive(path, head, rows, n_lines, units, up_axis)
            return _read_wide(path, head, rows, n_lines, units, up_axis)
    except UnicodeDecodeError:
        near = f" near line {rows.line_num + 1}" if rows is not None else ""
        raise InputError(f"{path}: not a text CSV file (bytes that are not UTF-8{near}); corrupt?") from None
    except csv.Error as e:
        raise InputError(f"{path}: not a readable CSV file ({e}); corrupt?") from None
    except OSError as e:
        raise InputError(f"{path}: cannot read ({e.strerror})") from None


def _to_float(head: list[list[str]], rest, n_lines: int, width: int, first_line: int, path: Path) -> np.ndarray:
    """The data rows (``head``, then what ``rest`` still yields) as a (rows, width) float array; an empty or
    ``nan`` cell is NaN. Converted CHUNK_ROWS at a time into an array of at most ``n_lines`` rows, whose
    size (and that of its copies) is checked against the memory available first."""
    # the array, its valid rows, the markers and their scaled copy: four arrays of about its size at once
    check_fits(4 * n_lines * width * 8, f"{path}: {n_lines} lines x {width} columns of float64")
    out = np.full((n_lines, width), np.nan)
    rows = itertools.chain(head, rest)
    n = 0
    while chunk := list(itertools.islice(rows, CHUNK_ROWS)):
        try:  # the common case: every row complete, every cell a number
            block = np.array([r[:width] for r in chunk], dtype=float)
            if block.shape != (len(chunk), width):
                raise ValueError("short rows")
            out[n : n + len(chunk)] = block
        except ValueError:
            _cells(chunk, out[n : n + len(chunk)], width, first_line + n, path, rows)
        n += len(chunk)
    return out[:n]


def _cells(chunk: list[list[str]], out: np.ndarray, width: int, first_line: int, path: Path, rows) -> None:
    """Cell by cell into ``out``: empty cells and ``nan`` stay NaN; a short or non-numeric row is named."""
    for i, r in enumerate(chunk):
        if len(r) < width and any(c.strip() for c in r):
            # a short final row is a truncated file; a short row elsewhere is corrupt
            last = i == len(chunk) - 1 and next(rows, None) is None
            raise InputError(
                f"{path}: {'last row' if last else 'row'} {first_line + i} has {len(r)} of {width} columns "
                "(truncated or corrupt file)"
            )
        for j, c in enumerate(r[:width]):
            c = c.strip()
            if c and c.lower() != "nan":
                try:
                    out[i, j] = float(c)
                except ValueError:
                    raise InputError(f"{path}: row {first_line + i}, column {j + 1}: {c!r} is not a number") from None


def _read_motive(path: Path, rows, rest, n_lines: int, units: str, up_axis: str) -> MarkerRecording:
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
    data = _to_float(rows[frame_row + 1 :], rest, n_lines, width, frame_row + 2, path)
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


def _read_wide(path: Path, rows, rest, n_lines: int, units: str, up_axis: str) -> MarkerRecording:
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
    data = _to_float(rows[1:], rest, n_lines, len(head), 2, path)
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


def csv_span(path) -> float | None:
    """The recording's duration, s, from its first and last data rows' time cells only (the memory
    pre-flight, ``lfd.limits``); None when those rows do not tell (the reader says what is wrong)."""
    path = Path(path)
    try:
        with open(path, encoding="utf-8-sig", errors="strict", newline="") as f:
            head = list(itertools.islice(csv.reader(f), HEADER_ROWS + 1))
        with open(path, "rb") as f:  # the last 4 kB hold the last row
            f.seek(max(0, os.fstat(f.fileno()).st_size - 4096))
            tail = f.read().decode("utf-8", "replace")
    except (OSError, UnicodeDecodeError, csv.Error):
        return None
    cells = [[c.strip() for c in r] for r in head]
    frame = next((i for i, r in enumerate(cells) if r and r[0] == "Frame"), None)
    if frame is not None:  # a Motive export: Frame,Time (Seconds),...
        tcol, first = 1, frame + 1
    else:
        names = [h.lower() for h in cells[0]] if cells else []
        tcol = next((j for j, h in enumerate(names) if h in ("time", "t", "time (seconds)", "time_s")), None)
        first = 1
    last = [ln for ln in tail.splitlines() if ln.strip()][-1:]
    if tcol is None or first >= len(cells) or not last:
        return None
    try:
        t0 = float(cells[first][tcol])
        t1 = float(next(csv.reader(last))[tcol])
    except (ValueError, IndexError, csv.Error):
        return None
    span = t1 - t0
    return span if span > 0 and np.isfinite(span) else None
