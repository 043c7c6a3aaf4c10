"""The artefact store: each stage's outputs in the run directory, written atomically.

Layout (``<h>`` is the stage's config hash)::

    <run_dir>/artefacts/<stage>/<h>/<name>.npz     arrays of one artefact (a list: <name>.<i>.npz)
    <run_dir>/artefacts/<stage>/<h>/<name>.json    its metadata: type, scalar fields, units, frames
    <run_dir>/artefacts/<stage>/<h>/figures/       the stage's figures (published to <run_dir>/figures/
                                                   when the run finishes)
    <run_dir>/artefacts/<stage>/<h>/stage.json     the manifest, written LAST: config, config_hash,
                                                   summary, seconds, figures, sha256 of every file

Every file goes to a temporary name first and is renamed into place, so a killed run never leaves
a half-written file under a real name.  A stage counts as done only if its manifest exists, its
``config_hash`` matches and every listed file still has its recorded sha256; anything else is redone.
Results of different configs live side by side, so a run into an existing run directory (which
may fail halfway) never overwrites what an earlier run finished there.

Reading never runs code named by the files: an artefact's ``type`` is looked up among the classes
``lfd.types`` allows (``ARTEFACT_TYPES``), anything else is refused.  The sha256 in a manifest only
detects damage; anyone who writes a run folder can write matching hashes.  Files are written with
the user's umask (0644 by default), like any other file they create.
"""
from __future__ import annotations

import dataclasses
import hashlib
import io
import json
import os
import tempfile
from pathlib import Path
from typing import Any

import numpy as np

from lfd.errors import LfdError
from lfd.types import ARTEFACT_TYPES

MANIFEST = "stage.json"
FORMAT_VERSION = 1

# Units and frames of the artefact types, recorded in each artefact's JSON (docs/artefacts.md).
TYPE_META: dict[str, dict[str, Any]] = {
    "MarkerRecording": {"units": {"t": "s", "markers": "m", "wrench": "N, N*m"}, "frames": {"markers": "W", "wrench": "R"}},
    "PoseTrajectory": {"units": {"t": "s", "p_R_G": "m", "d_G": "m", "residual_rms": "m"}, "frames": {"p_R_G": "R", "R_R_G": "R"}},
    "Reference": {"units": {"t": "s", "p": "m", "d": "m", "cov": "SI of [p m, r rad, d m]"}, "frames": {"p": "R", "R": "R"}},
    "Placement": {"units": {"bases": "m, m, rad", "q": "rad", "qd": "rad/s", "err_pos": "m", "err_rot": "rad"}, "frames": {"bases": "R", "T_R_S": "R"}},
    "Calibration": {"units": {"dq": "rad", "T_R_S": "m"}, "frames": {"T_R_S": "R"}},
    "Replay": {"units": {"t": "s", "q": "rad", "tau": "N*m", "wrench": "N, N*m", "box_pose": "m, quat wxyz"}, "frames": {"wrench": "R", "box_pose": "R"}},
}


def _figure_files(png: Path) -> list[Path]:
    """A listed figure and, when it was written, its vector twin (same stem, ``.pdf``)."""
    if not png.is_file():
        return []
    twin = png.with_suffix(".pdf")
    return [png] + ([twin] if twin != png and twin.is_file() else [])


class ArtefactError(LfdError):
    """A stored artefact that lfd will not read (an unknown type, fields that do not fit)."""

    exit_code = 2


def _read_umask() -> int:
    old = os.umask(0o022)
    os.umask(old)
    return old


# mkstemp creates files 0600; the store's files get the mode any file the user creates gets
_FILE_MODE = 0o666 & ~_read_umask()


def _atomic_write(path: Path, data: bytes) -> None:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "wb") as f:
            f.write(data)
            f.flush()
            os.fsync(f.fileno())
        os.chmod(tmp, _FILE_MODE)
        os.replace(tmp, path)
    except BaseException as e:
        Path(tmp).unlink(missing_ok=True)
        if isinstance(e, OSError) and not e.filename:  # name the file (a full disk says nothing else)
            raise OSError(e.errno, e.strerror, str(path)) from e
        raise


def _sha(data: bytes) -> str:
    return hashlib.sha256(data).hexdigest()


def _is_array(v: Any) -> bool:
    return isinstance(v, np.ndarray)


def _encode(obj: Any) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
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


def _class_of(meta: Any, where: Path | str) -> type | None:
    """The class an artefact's JSON names, only from ``ARTEFACT_TYPES``; None for a dict of arrays."""
    t = meta.get("type") if isinstance(meta, dict) else None
    if t == "dict":
        return None
    cls = ARTEFACT_TYPES.get(t) if isinstance(t, str) else None
    if cls is None:
        raise ArtefactError(f"{where}: artefact type {t!r} is not one of lfd's artefact types "
                            f"({', '.join(sorted(ARTEFACT_TYPES))} or dict); refusing to read it")
    return cls


def _decode(arrays: dict[str, np.ndarray], meta: dict[str, Any], where: Path | str = "artefact") -> Any:
    """Rebuild one artefact; its class only from ``ARTEFACT_TYPES`` (nothing is imported)."""
    cls = _class_of(meta, where)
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


class ArtefactStore:
    def __init__(self, run_dir: str | Path):
        self.run_dir = Path(run_dir)
        self.root = self.run_dir / "artefacts"

    def stage_dir(self, stage: str, config_hash: str | None = None) -> Path:
        """The folder of one stage result; ``None``: the run's current one (see ``current_hash``)."""
        h = config_hash or self.current_hash(stage)
        return self.root / stage / (h or "<none>")

    def current_hash(self, stage: str) -> str | None:
        """The hash the run's summary.json names for ``stage``, else the newest finished result."""
        try:
            h = json.loads((self.run_dir / "summary.json").read_text())["stages"][stage]["config_hash"]
            if (self.root / stage / h / MANIFEST).exists():
                return h
        except (OSError, ValueError, KeyError, TypeError):
            pass
        found = sorted((self.root / stage).glob(f"*/{MANIFEST}"), key=lambda p: p.stat().st_mtime)
        return found[-1].parent.name if found else None

    def _write(self, path: Path, data: bytes, files: dict[str, str], base: Path) -> None:
        _atomic_write(path, data)
        files[path.relative_to(base).as_posix()] = _sha(data)

    def _save_one(self, d: Path, stem: str, obj: Any, files: dict[str, str], extra_meta: dict) -> None:
        arrays, meta = _encode(obj)
        buf = io.BytesIO()
        np.savez_compressed(buf, **{k.replace("/", "__"): v for k, v in arrays.items()})
        meta = {**meta, "arrays": {k: [list(v.shape), str(v.dtype)] for k, v in arrays.items()}, **extra_meta}
        self._write(d / f"{stem}.npz", buf.getvalue(), files, d)
        self._write(d / f"{stem}.json", json.dumps(meta, indent=1, default=str).encode(), files, d)

    def save(self, stage: str, artefacts: dict[str, Any], *, config: Any, config_hash: str,
             summary: dict | None = None, seconds: float | None = None, figures: list[str] | None = None) -> None:
        """Write a stage's artefacts, then its manifest (the commit point).

        ``figures``: paths relative to the run directory of figures the stage wrote (under
        ``stage_dir(stage, config_hash)/figures``); their hashes go into the manifest too.
        """
        d = self.stage_dir(stage, config_hash)
        (d / MANIFEST).unlink(missing_ok=True)  # redoing this result: the old one is no longer trusted
        files: dict[str, str] = {}
        layout: dict[str, Any] = {}
        extra = {"stage": stage, "config": config, "config_hash": config_hash}
        for name, obj in artefacts.items():
            if isinstance(obj, list):
                for i, item in enumerate(obj):
                    self._save_one(d, f"{name}.{i:03d}", item, files, extra)
                layout[name] = {"list": len(obj)}
            else:
                self._save_one(d, name, obj, files, extra)
                layout[name] = {"list": None}
        for f in figures or []:
            for p in _figure_files(self.run_dir / f):
                if d in p.parents:
                    files[p.relative_to(d).as_posix()] = _sha(p.read_bytes())
        manifest = {
            "format": FORMAT_VERSION, "stage": stage, "config_hash": config_hash, "config": config,
            "summary": summary or {}, "seconds": seconds, "figures": figures or [],
            "artefacts": layout, "files": files,
        }
        _atomic_write(d / MANIFEST, json.dumps(manifest, indent=1, default=str).encode())

    def manifest(self, stage: str, config_hash: str | None = None) -> dict | None:
        p = self.stage_dir(stage, config_hash) / MANIFEST
        try:
            return json.loads(p.read_text())
        except (OSError, ValueError):
            return None

    def is_done(self, stage: str, config_hash: str) -> bool:
        """True only for a complete result of this exact config, every file intact."""
        m = self.manifest(stage, config_hash)
        if not m or m.get("format") != FORMAT_VERSION or m.get("config_hash") != config_hash:
            return False
        d = self.stage_dir(stage, config_hash)
        for name, sha in m["files"].items():
            try:
                if _sha((d / name).read_bytes()) != sha:
                    return False
            except OSError:
                return False
        return True

    def load(self, stage: str, config_hash: str | None = None) -> dict[str, Any]:
        """The typed artefacts of one stage result (``None``: the run's current one)."""
        m = self.manifest(stage, config_hash)
        d = self.stage_dir(stage, config_hash)
        if m is None:
            raise FileNotFoundError(f"{d}: no finished '{stage}' stage here")
        out: dict[str, Any] = {}
        for name, lay in m["artefacts"].items():
            stems = [name] if lay["list"] is None else [f"{name}.{i:03d}" for i in range(lay["list"])]
            objs = []
            for stem in stems:
                meta = json.loads((d / f"{stem}.json").read_text())
                _class_of(meta, d / f"{stem}.json")  # refuse an unknown type before reading further
                with np.load(d / f"{stem}.npz", allow_pickle=False) as z:
                    arrays = {k.replace("__", "/"): z[k] for k in z.files}
                objs.append(_decode(arrays, meta, d / f"{stem}.json"))
            out[name] = objs[0] if lay["list"] is None else objs
        return out

    def check_types(self) -> None:
        """Refuse (ArtefactError) a run folder holding an artefact of a type lfd does not read."""
        for meta_file in sorted(self.root.glob("*/*/*.json")):
            if meta_file.name == MANIFEST:
                continue
            try:
                meta = json.loads(meta_file.read_text())
            except (OSError, ValueError):
                continue  # damaged: the manifest's sha256 check makes the stage redo it
            _class_of(meta, meta_file)

    def publish_figures(self, stage: str, config_hash: str) -> list[str]:
        """Copy a finished stage's figures to <run_dir>/figures/ (atomically); their new paths."""
        m = self.manifest(stage, config_hash) or {}
        out = []
        for f in m.get("figures", []):
            for i, src in enumerate(_figure_files(self.run_dir / f)):
                dst = self.run_dir / "figures" / src.name
                _atomic_write(dst, src.read_bytes())
                if i == 0:  # the listed figure; its vector twin travels with it
                    out.append(dst.relative_to(self.run_dir).as_posix())
        return out
