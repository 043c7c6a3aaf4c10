"""What every reader shares: SI units, ground-truth files, file globs, missing and implausible samples."""

from __future__ import annotations

import glob
from pathlib import Path

import numpy as np

from lfd.errors import InputError
from lfd.mocap import faults

LENGTH = {
    "m": 1.0,
    "meter": 1.0,
    "meters": 1.0,
    "metres": 1.0,
    "mm": 1e-3,
    "millimeters": 1e-3,
    "millimetres": 1e-3,
    "cm": 1e-2,
    "centimeters": 1e-2,
    "centimetres": 1e-2,
}
FORCE = {"n": 1.0, "kn": 1e3}
MOMENT = {
    "nm": 1.0,
    "n.m": 1.0,
    "n*m": 1.0,
    "n-m": 1.0,
    "n m": 1.0,
    "nmm": 1e-3,
    "n.mm": 1e-3,
    "n*mm": 1e-3,
    "knm": 1e3,
}
WRENCH = ("Fx", "Fy", "Fz", "Mx", "My", "Mz")
Y_UP_TO_Z_UP = np.array([[1.0, 0, 0], [0, 0, -1.0], [0, 1.0, 0]])


def length_scale(unit: str, where: str) -> float:
    u = unit.strip().lower()
    if u not in LENGTH:
        raise InputError(f"{where}: length unit {unit!r} unknown; expected one of m, cm, mm")
    return LENGTH[u]


def truth_path(path: Path) -> Path:
    return (
        path.with_name(path.name[: -len(path.suffix)] + ".truth.npz")
        if path.suffix
        else path.with_name(path.name + ".truth.npz")
    )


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


def clean_coordinates(Y: np.ndarray, notes: list[str]) -> np.ndarray:
    """Non-finite (inf) and implausible coordinates -> NaN (missing), counted in ``notes``."""
    Y, n_nf, n_big = faults.missing_coordinates(Y)
    if n_nf or n_big:
        notes.append(faults.coordinates_note(n_nf, n_big))
    return Y


def clean_wrench(wrench_t, wrench, path, notes: list[str]):
    """Non-finite / implausible wrench samples dropped; none usable -> (None, None), with a note."""
    wrench_t, wrench, wn = faults.clean_wrench(wrench_t, wrench, str(path))
    notes.extend(wn)
    return wrench_t, wrench


def check_time(t: np.ndarray, path) -> None:
    bad = ~np.isfinite(t)
    if bad.any():
        raise InputError(
            f"{path}: {int(bad.sum())} non-finite time value(s) (first: {t[bad][0]!r}); expected finite times in s"
        )
