"""C3D recordings (``demos=c3d``): checked in pure Python, then read by ezc3d in a bounded child.

See the package docstring for the layout and units accepted. ezc3d is imported inside functions.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from lfd.errors import InputError
from lfd.mocap.c3dcheck import check_c3d
from lfd.mocap.readers.common import FORCE, MOMENT, WRENCH, clean_coordinates, clean_wrench, length_scale, load_truth
from lfd.sandbox import ChildFailed, can_fork, run_bounded
from lfd.types import MarkerRecording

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


def read_ezc3d(path: Path, layout) -> dict:
    """ezc3d on a file that passed ``check_c3d``, in a bounded child process where fork exists."""
    try:
        if can_fork():
            import ezc3d  # noqa: F401 - imported once here, inherited by every child

            return run_bounded(
                _ezc3d_extract, (str(path),), C3D_TIMEOUT_S + layout.file_size / 1e6, C3D_MEMORY + 40 * layout.file_size
            )
        return _ezc3d_extract(str(path))
    except ChildFailed as e:
        raise InputError(f"{path}: not a readable C3D file (ezc3d {e}); expected a C3D file ezc3d can read") from None
    except Exception as e:  # noqa: BLE001 - ezc3d raises ValueError/OSError/RuntimeError on bad files
        msg = str(e).splitlines()[0] if str(e) else type(e).__name__
        raise InputError(f"{path}: not a readable C3D file (truncated or corrupt?): {msg}") from None


def read_c3d(
    path, units: str = "auto", forces: dict[str, str] | None = None, wrench_sign: float = 1.0, tare_s: float = 0.0
) -> MarkerRecording:
    path = Path(path)
    layout = check_c3d(path)  # header + parameter section in pure Python: InputError, never a crash
    d = read_ezc3d(path, layout)
    labels, pts, res, rate = d["labels"], d["pts"], d["res"], d["rate"]
    an, a_labels, a_units, a_rate = d["an"], d["a_labels"], d["a_units"], d["a_rate"]
    unit_file = d["unit"]
    if pts.ndim != 3 or pts.shape[1] != len(labels):
        raise InputError(f"{path}: POINT data shape {pts.shape} does not match {len(labels)} POINT:LABELS")
    if layout.frames is not None and pts.shape[2] < layout.frames:
        raise InputError(
            f"{path}: truncated C3D: the header promises {layout.frames} frames, the file holds {pts.shape[2]}"
        )
    if layout.frames is None and layout.frame_bytes:
        held = (layout.file_size - layout.data_offset) // layout.frame_bytes - 512 // layout.frame_bytes  # - padding
        if held > pts.shape[2]:
            raise InputError(
                f"{path}: long C3D (>= 65535 frames) holding at least {held} frames, ezc3d reads only "
                f"{pts.shape[2]}; expected a recording of at most 65534 frames (split it)"
            )
    n = pts.shape[2]
    if n < 2:
        raise InputError(f"{path}: {n} point frame(s); expected a recording of at least 2 frames (truncated?)")
    if not rate > 0:
        raise InputError(f"{path}: POINT:RATE={rate}; expected > 0 Hz")
    unit = unit_file if units == "auto" else units
    if not unit:
        raise InputError(f"{path}: POINT:UNITS missing; set demos.units to m, cm or mm")
    scale = length_scale(unit, f"{path}: POINT:UNITS")
    with np.errstate(over="ignore", invalid="ignore"):
        Y = np.transpose(pts[:3], (2, 1, 0)) * scale  # (N, M, 3)
    bad = res[0].T < 0 if res.size else np.zeros(Y.shape[:2], bool)
    Y[bad] = np.nan
    notes = [f"POINT:UNITS {unit} -> m (x{scale:g})" if scale != 1 else "POINT:UNITS m"]
    if units != "auto" and unit_file and unit_file.lower() != units.lower():
        notes.append(f"file says {unit_file!r}, overridden by demos.units={units}")
    Y = clean_coordinates(Y, notes)
    t = np.arange(n) / rate

    wrench_t = wrench = None
    cols = _wrench_columns(a_labels, forces, path)
    if cols is not None:
        n_ch = an.shape[1] if an.ndim == 3 else 0
        if max(cols) >= n_ch:
            k = max(cols)
            raise InputError(
                f"{path}: analog channel {a_labels[k]!r} is number {k + 1} of ANALOG:LABELS but the file "
                f"holds {n_ch} analog channel(s); expected a label per channel"
            )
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
                raise InputError(
                    f"{path}: ANALOG:UNITS of {a_labels[ci]!r} is {u!r}; expected "
                    f"{'N or kN' if k < 3 else 'N*m or Nmm'}"
                )
            fac.append(f)
        with np.errstate(over="ignore", invalid="ignore"):
            wrench = A * np.asarray(fac) * wrench_sign
        wrench_t = np.arange(A.shape[0]) / a_rate
        if any(f != 1 for f in fac):
            notes.append("ANALOG force/moment units -> N, N*m")
        notes.append(f"wrench from ANALOG {[a_labels[ci] for ci in cols]} at {a_rate:g} Hz")
        wrench_t, wrench = clean_wrench(wrench_t, wrench, path, notes)
        wrench = _tare(wrench_t, wrench, tare_s)
    return MarkerRecording(
        trial=path.stem,
        t=t,
        labels=labels,
        markers=Y,
        wrench_t=wrench_t,
        wrench=wrench,
        source=str(path),
        units_note="; ".join(notes),
        truth=load_truth(path),
    )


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
                raise InputError(
                    f"{path}: analog channel {forces[k]!r} (demos.forces.{k}) not in ANALOG:LABELS {a_labels}"
                )
            idx.append(a_labels.index(forces[k]))
        return idx
    low = [s.lower() for s in a_labels]
    idx = []
    for k in WRENCH:
        kl = k.lower()
        cand = [i for i, s in enumerate(low) if s == kl or s.split(".")[-1].rstrip("0123456789") == kl]
        if len(cand) > 1:
            raise InputError(
                f"{path}: several analog channels look like {k}: {[a_labels[i] for i in cand]}; "
                "set demos.forces to choose"
            )
        idx.append(cand[0] if cand else None)
    found = [i for i in idx if i is not None]
    if not found:
        return None
    if len(found) < 6:
        miss = [k for k, i in zip(WRENCH, idx) if i is None]
        raise InputError(
            f"{path}: force/torque channels incomplete, missing {miss} among ANALOG:LABELS {a_labels}; set demos.forces"
        )
    return idx


def _tare(t, w, tare_s: float):
    if tare_s > 0 and w is not None and len(t):
        m = (t <= t[0] + tare_s) & np.isfinite(w).all(1)
        if m.any():
            w = w - w[m].mean(0)
    return w


def c3d_span(path) -> float | None:
    """The recording's duration, s, from its header and parameters only (frames / POINT:RATE; the memory
    pre-flight, ``lfd.limits``); None when they do not tell (the reader says what is wrong)."""
    try:
        layout = check_c3d(Path(path))
        frames = layout.frames or (layout.file_size - layout.data_offset) // max(layout.frame_bytes, 1)
        rate = layout.groups["POINT"]["RATE"].numbers()[0]
    except (InputError, KeyError, IndexError, TypeError):
        return None
    span = (frames - 1) / rate if rate > 0 else 0.0
    return span if span > 0 and np.isfinite(span) else None
