"""One artefact as npz arrays and JSON metadata (type, scalar fields, units, frames), and back.

Reading never runs code named by the files: an artefact's ``type`` is looked up among the classes
``lfd.types`` allows (``ARTEFACT_TYPES``), anything else is refused.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import Any

import numpy as np

from lfd.errors import LfdError
from lfd.types import ARTEFACT_TYPES

# Units and frames of the artefact types, recorded in each artefact's JSON (docs/artefacts.md).
TYPE_META: dict[str, dict[str, Any]] = {
    "MarkerRecording": {
        "units": {"t": "s", "markers": "m", "wrench": "N, N*m"},
        "frames": {"markers": "W", "wrench": "R"},
    },
    "PoseTrajectory": {
        "units": {"t": "s", "p_R_G": "m", "d_G": "m", "residual_rms": "m"},
        "frames": {"p_R_G": "R", "R_R_G": "R"},
    },
    "Reference": {
        "units": {"t": "s", "p": "m", "d": "m", "cov": "SI of [p m, r rad, d m]"},
        "frames": {"p": "R", "R": "R"},
    },
    "Placement": {
        "units": {"bases": "m, m, rad", "q": "rad", "qd": "rad/s", "err_pos": "m", "err_rot": "rad"},
        "frames": {"bases": "R", "T_R_S": "R"},
    },
    "Calibration": {"units": {"dq": "rad", "T_R_S": "m"}, "frames": {"T_R_S": "R"}},
    "Replay": {
        "units": {"t": "s", "q": "rad", "tau": "N*m", "wrench": "N, N*m", "box_pose": "m, quat wxyz"},
        "frames": {"wrench": "R", "box_pose": "R"},
    },
}


class ArtefactError(LfdError):
    """A stored artefact that lfd will not read (an unknown type, fields that do not fit)."""

    exit_code = 2


def _is_array(v: Any) -> bool:
    return isinstance(v, np.ndarray)


def encode(obj: Any) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
    """Split one artefact into npz arrays and JSON metadata."""
    arrays: dict[str, np.ndarray] = {}
    if dataclasses.is_dataclass(obj) and not isinstance(obj, type):
        cls = type(obj)
        fields: dict[str, Any] = {}
        for f in dataclasses.fields(obj):
            v = getattr(obj, f.name)
            if _is_array(v):
                arrays[f.name] = v
            elif isinstance(v, dict) and v and all(_is_array(x) for x in v.values()):
                for k, x in v.items():
                    arrays[f"{f.name}/{k}"] = x
                fields[f.name] = {"__arrays__": sorted(v)}
            else:
                fields[f.name] = v
        meta = {"type": f"{cls.__module__}.{cls.__qualname__}", "fields": fields, **TYPE_META.get(cls.__name__, {})}
    elif isinstance(obj, dict):
        bad = [k for k, v in obj.items() if not _is_array(v)]
        if bad:
            raise TypeError(f"artefact dict values must be numpy arrays; {bad} are not")
        arrays, meta = dict(obj), {"type": "dict"}
    else:
        raise TypeError(f"cannot store artefact of type {type(obj).__name__}")
    return arrays, meta


def class_of(meta: Any, where: Path | str) -> type | None:
    """The class an artefact's JSON names, only from ``ARTEFACT_TYPES``; None for a dict of arrays."""
    t = meta.get("type") if isinstance(meta, dict) else None
    if t == "dict":
        return None
    cls = ARTEFACT_TYPES.get(t) if isinstance(t, str) else None
    if cls is None:
        raise ArtefactError(
            f"{where}: artefact type {t!r} is not one of lfd's artefact types "
            f"({', '.join(sorted(ARTEFACT_TYPES))} or dict); refusing to read it"
        )
    return cls


def decode(arrays: dict[str, np.ndarray], meta: dict[str, Any], where: Path | str = "artefact") -> Any:
    """Rebuild one artefact; its class only from ``ARTEFACT_TYPES`` (nothing is imported)."""
    cls = class_of(meta, where)
    if cls is None:
        return arrays
    t = meta["type"]
    fields = meta.get("fields")
    allowed = {f.name for f in dataclasses.fields(cls)}
    names = set(fields if isinstance(fields, dict) else ()) | {a.split("/")[0] for a in arrays}
    unknown = sorted(n for n in names if n not in allowed)
    if not isinstance(fields, dict) or unknown:
        raise ArtefactError(f"{where}: fields {unknown or fields!r} do not fit artefact type {t}")
    kw: dict[str, Any] = {}
    for name, v in fields.items():
        if isinstance(v, dict) and "__arrays__" in v:
            kw[name] = {k: arrays[f"{name}/{k}"] for k in v["__arrays__"]}
        else:
            kw[name] = v
    for name, v in arrays.items():
        if "/" not in name:
            kw[name] = v
    try:
        return cls(**kw)
    except (TypeError, ValueError) as e:
        raise ArtefactError(f"{where}: cannot rebuild artefact type {t} ({e})") from None
