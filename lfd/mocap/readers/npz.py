"""NPZ recordings (``demos=npz``): arrays t, labels, markers, optional wrench and truth (see the package docstring)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from lfd.errors import InputError
from lfd.mocap.readers.common import check_time, clean_coordinates, clean_wrench, length_scale, load_truth
from lfd.types import MarkerRecording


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
    scale = length_scale(unit, f"{path}: units")
    Y = _npz_float(d, "markers", path)
    if Y.ndim != 3 or Y.shape[-1] != 3:
        raise InputError(f"{path}: markers shape {Y.shape}; expected (N, M, 3)")
    truth = {k[len("truth_") :]: v for k, v in d.items() if k.startswith("truth_")} or load_truth(path)
    notes = [f"npz units {unit} -> m (x{scale:g})" if scale != 1 else "npz units m"]
    t = _npz_float(d, "t", path)
    check_time(t, path)
    with np.errstate(over="ignore", invalid="ignore"):
        Y = clean_coordinates(Y * scale, notes)
    wrench_t = _npz_float(d, "wrench_t", path) if "wrench_t" in d else None
    wrench = _npz_float(d, "wrench", path) if "wrench" in d else None
    if (wrench is None) != (wrench_t is None):
        raise InputError(
            f"{path}: npz has {'wrench' if wrench is not None else 'wrench_t'} without "
            f"{'wrench_t' if wrench is not None else 'wrench'}; expected both or neither"
        )
    wrench_t, wrench = clean_wrench(wrench_t, wrench, path, notes)
    return MarkerRecording(
        trial=path.stem,
        t=t,
        labels=[str(s) for s in d["labels"]],
        markers=Y,
        wrench_t=wrench_t,
        wrench=wrench,
        source=str(path),
        units_note="; ".join(notes),
        truth=truth,
    )


def _npz_float(d: dict, key: str, path) -> np.ndarray:
    a = d[key]
    if a.dtype.kind not in "biuf":  # text, objects, complex: not coordinates
        raise InputError(f"{path}: npz array {key!r} has dtype {a.dtype}; expected numbers (float)")
    return np.asarray(a, float)


def npz_span(path) -> float | None:
    """The recording's duration, s, from its ``t`` array only (the memory pre-flight, ``lfd.limits``); None
    when it does not tell (the reader says what is wrong)."""
    try:
        with np.load(path, allow_pickle=False) as z:
            t = np.asarray(z["t"], float).ravel()
    except Exception:  # noqa: BLE001 - an estimate: the reader reports the file
        return None
    span = float(t[-1] - t[0]) if t.size > 1 else 0.0
    return span if span > 0 and np.isfinite(span) else None
