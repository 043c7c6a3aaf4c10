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

One artefact's npz and JSON are made and read by ``lfd.artefact_codec`` (which never runs code named
by the files).  The sha256 in a manifest only detects damage; anyone who writes a run folder can
write matching hashes.  Files are written with the user's umask (0644 by default), like any other
file they create.
"""

from __future__ import annotations

import io
import json
import re
from pathlib import Path
from typing import Any

import numpy as np

from lfd.artefact_codec import ArtefactError, class_of, decode, encode
from lfd.errors import LfdError
from lfd.safe_io import UnsafePathError, atomic_write, inside, read_bytes, sha256, write_bytes

_atomic_write = atomic_write  # the unchecked form, for callers that chose the path themselves

MANIFEST = "stage.json"
FORMAT_VERSION = 1

_sha = sha256


# a stage result's folder name: its config hash, one plain name (a summary.json may name no other folder)
_HASH = re.compile(r"[A-Za-z0-9_-]{1,64}")
_MAX_JSON = 1 << 26  # bytes: an artefact's JSON or a manifest beyond this is not one lfd wrote
_MAX_LIST = 100_000  # items in one listed artefact (also bounded by the files the manifest lists)


def _manifest_error(where: Path, what: str) -> ArtefactError:
    return ArtefactError(f"{where}: {what}; not a manifest lfd wrote (delete the folder to redo the stage)")


def check_manifest(m: Any, where: Path) -> dict:
    """The manifest if its structure is the one lfd writes (ArtefactError naming the field otherwise)."""
    if not isinstance(m, dict):
        raise _manifest_error(where, f"expected a JSON object, got {type(m).__name__}")
    for key, typ in (("artefacts", dict), ("files", dict), ("figures", list), ("summary", dict)):
        if not isinstance(m.get(key), typ):
            raise _manifest_error(where, f"'{key}' is {type(m.get(key)).__name__}, expected {typ.__name__}")
    for name, sha in m["files"].items():
        if not isinstance(sha, str):
            raise _manifest_error(where, f"files[{name!r}] is not a sha256 string")
    for name, lay in m["artefacts"].items():
        n = lay.get("list") if isinstance(lay, dict) else "missing"
        if not isinstance(name, str) or not (
            n is None or (type(n) is int and 0 <= n <= min(_MAX_LIST, len(m["files"])))
        ):
            raise _manifest_error(where, f"artefacts[{name!r}].list={n!r}, expected null or a count of listed files")
    return m


# what the built-in stages store under each name: a run folder claiming otherwise is refused on reading
EXPECTED_TYPES = {
    ("demos", "recordings"): "MarkerRecording",
    ("filter", "trajectories"): "PoseTrajectory",
    ("filter", "task_frames"): "TaskFrames",
    ("regressor", "reference"): "Reference",
    ("placement", "placement"): "Placement",
    ("calibration", "calibration"): "Calibration",
    ("replay", "replay"): "Replay",
}
_LISTED = ("MarkerRecording", "PoseTrajectory", "TaskFrames")  # one per trial


class ArtefactStore:
    def __init__(self, run_dir: str | Path):
        self.run_dir = Path(run_dir)
        self.root = self.run_dir / "artefacts"

    def _rel(self, stage: str, config_hash: str) -> str:
        if not isinstance(config_hash, str) or not (_HASH.fullmatch(config_hash) or config_hash == "<none>"):
            raise ArtefactError(
                f"{self.run_dir}: stage '{stage}' config hash {config_hash!r} is not a hash lfd made; "
                f"refusing to read outside artefacts/{stage}/"
            )
        return f"artefacts/{stage}/{config_hash}"

    def stage_dir(self, stage: str, config_hash: str | None = None) -> Path:
        """The folder of one stage result; ``None``: the run's current one (see ``current_hash``)."""
        h = config_hash or self.current_hash(stage)
        return inside(self.run_dir, self._rel(stage, h or "<none>"), "stage folder")

    def current_hash(self, stage: str) -> str | None:
        """The hash the run's summary.json names for ``stage``, else the newest finished result."""
        try:
            h = json.loads(read_bytes(self.run_dir, "summary.json", _MAX_JSON))["stages"][stage]["config_hash"]
            if (
                isinstance(h, str)
                and _HASH.fullmatch(h)
                and inside(self.run_dir, f"{self._rel(stage, h)}/{MANIFEST}").is_file()
            ):
                return h
        except (OSError, ValueError, KeyError, TypeError, LfdError):
            pass
        base = self.root / stage
        if not base.is_dir() or base.is_symlink() or self.root.is_symlink():
            return None
        found = sorted(
            (
                p
                for p in base.glob(f"*/{MANIFEST}")
                if _HASH.fullmatch(p.parent.name) and not p.parent.is_symlink() and not p.is_symlink()
            ),
            key=lambda p: p.stat().st_mtime,
        )
        return found[-1].parent.name if found else None

    def _write(self, rel: str, name: str, data: bytes, files: dict[str, str]) -> None:
        write_bytes(self.run_dir, f"{rel}/{name}", data)
        files[name] = _sha(data)

    def _save_one(self, rel: str, stem: str, obj: Any, files: dict[str, str], extra_meta: dict) -> None:
        arrays, meta = encode(obj)
        buf = io.BytesIO()
        np.savez_compressed(buf, **{k.replace("/", "__"): v for k, v in arrays.items()})
        meta = {**meta, "arrays": {k: [list(v.shape), str(v.dtype)] for k, v in arrays.items()}, **extra_meta}
        self._write(rel, f"{stem}.npz", buf.getvalue(), files)
        self._write(rel, f"{stem}.json", json.dumps(meta, indent=1, default=str).encode(), files)

    def figure_names(self, stage: str, config_hash: str, figures: Any) -> list[str]:
        """The names (in the result's ``figures/``) a manifest's ``figures`` list gives; anything that is
        not ``artefacts/<stage>/<hash>/figures/<name>`` is refused."""
        prefix = f"{self._rel(stage, config_hash)}/figures/"
        out = []
        for f in figures if isinstance(figures, list) else [figures]:
            name = f[len(prefix) :] if isinstance(f, str) and f.startswith(prefix) else None
            if not name or "/" in name or name in (".", ".."):
                raise ArtefactError(
                    f"{self.run_dir / prefix[:-9]}/{MANIFEST}: figure {f!r} is not a figure of this "
                    f"stage result ({prefix}NAME); refusing to read or copy it"
                )
            out.append(name)
        return out

    def _figure_files(self, rel: str, name: str) -> list[str]:
        """A listed figure and, when it was written, its vector twin (same stem, ``.pdf``): names in figures/."""
        d = self.run_dir / rel
        if not inside(d, f"figures/{name}").is_file():
            return []
        twin = str(Path(name).with_suffix(".pdf"))
        return [name] + ([twin] if twin != name and inside(d, f"figures/{twin}").is_file() else [])

    def save(
        self,
        stage: str,
        artefacts: dict[str, Any],
        *,
        config: Any,
        config_hash: str,
        summary: dict | None = None,
        seconds: float | None = None,
        figures: list[str] | None = None,
    ) -> None:
        """Write a stage's artefacts, then its manifest (the commit point).

        ``figures``: paths relative to the run directory of figures the stage wrote (under
        ``stage_dir(stage, config_hash)/figures``); their hashes go into the manifest too.
        """
        rel = self._rel(stage, config_hash)
        d = inside(self.run_dir, rel, "stage folder")
        if (d / MANIFEST).is_file() and not (d / MANIFEST).is_symlink():
            (d / MANIFEST).unlink()  # redoing this result: the old one is no longer trusted
        files: dict[str, str] = {}
        layout: dict[str, Any] = {}
        extra = {"stage": stage, "config": config, "config_hash": config_hash}
        for name, obj in artefacts.items():
            if isinstance(obj, list):
                for i, item in enumerate(obj):
                    self._save_one(rel, f"{name}.{i:03d}", item, files, extra)
                layout[name] = {"list": len(obj)}
            else:
                self._save_one(rel, name, obj, files, extra)
                layout[name] = {"list": None}
        for name in self.figure_names(stage, config_hash, list(figures or [])):
            for f in self._figure_files(rel, name):
                files[f"figures/{f}"] = _sha(read_bytes(d, f"figures/{f}"))
        manifest = {
            "format": FORMAT_VERSION,
            "stage": stage,
            "config_hash": config_hash,
            "config": config,
            "summary": summary or {},
            "seconds": seconds,
            "figures": figures or [],
            "artefacts": layout,
            "files": files,
        }
        write_bytes(self.run_dir, f"{rel}/{MANIFEST}", json.dumps(manifest, indent=1, default=str).encode())

    def manifest(self, stage: str, config_hash: str | None = None) -> dict | None:
        """The result's manifest; None if there is none, it cannot be read or its structure is not lfd's."""
        try:
            d = self.stage_dir(stage, config_hash)
            return check_manifest(json.loads(read_bytes(d, MANIFEST, _MAX_JSON)), d / MANIFEST)
        except (OSError, ValueError, LfdError):
            return None

    def is_done(self, stage: str, config_hash: str) -> bool:
        """True only for a complete result of this exact config, every file intact."""
        m = self.manifest(stage, config_hash)
        if not m or m.get("format") != FORMAT_VERSION or m.get("config_hash") != config_hash:
            return False
        d = self.stage_dir(stage, config_hash)
        for name, sha in m["files"].items():
            try:
                if _sha(read_bytes(d, name)) != sha:
                    return False
            except (OSError, LfdError):
                return False
        return True

    def load(self, stage: str, config_hash: str | None = None) -> dict[str, Any]:
        """The typed artefacts of one stage result (``None``: the run's current one)."""
        d = self.stage_dir(stage, config_hash)
        try:
            raw = json.loads(read_bytes(d, MANIFEST, _MAX_JSON))
        except FileNotFoundError:
            where = d if d.name != "<none>" else self.run_dir  # no result of the stage at all: name the run
            raise ArtefactError(f"{where}: no finished '{stage}' stage here") from None
        except (OSError, ValueError) as e:
            raise ArtefactError(f"{d / MANIFEST}: unreadable ({e})") from None
        m = check_manifest(raw, d / MANIFEST)
        out: dict[str, Any] = {}
        for name, lay in m["artefacts"].items():
            stems = [name] if lay["list"] is None else [f"{name}.{i:03d}" for i in range(lay["list"])]
            objs = [self._load_one(d, stem) for stem in stems]
            want = EXPECTED_TYPES.get((stage, name))
            wrong = [type(o).__name__ for o in objs if want is not None and type(o).__name__ != want]
            if wrong or (want is not None and (lay["list"] is None) != (want not in _LISTED)):
                raise ArtefactError(
                    f"{d}/{name}: the '{stage}' stage stores {name} as {want}"
                    f"{' (a list)' if want in _LISTED else ''}; this one is {wrong[0] if wrong else 'listed otherwise'}"
                )
            out[name] = objs[0] if lay["list"] is None else objs
        return out

    def _load_one(self, d: Path, stem: str) -> Any:
        where = d / f"{stem}.json"
        try:
            meta = json.loads(read_bytes(d, f"{stem}.json", _MAX_JSON))
            class_of(meta, where)  # refuse an unknown type before reading further
            with np.load(io.BytesIO(read_bytes(d, f"{stem}.npz")), allow_pickle=False) as z:
                arrays = {k.replace("__", "/"): z[k] for k in z.files}
        except LfdError:
            raise
        except Exception as e:  # noqa: BLE001 - a damaged or crafted file: name it and what was wrong
            raise ArtefactError(
                f"{d / stem}.{{json,npz}}: not an artefact lfd wrote ({type(e).__name__}: {e})"
            ) from None
        return decode(arrays, meta, where)

    def check_types(self) -> None:
        """Refuse (ArtefactError) a run folder holding an artefact of a type lfd does not read."""
        if not self.root.is_dir() or self.root.is_symlink():
            return
        for meta_file in sorted(self.root.glob("*/*/*.json")):
            if meta_file.name == MANIFEST:
                continue
            try:
                meta = json.loads(read_bytes(self.run_dir, meta_file.relative_to(self.run_dir).as_posix(), _MAX_JSON))
            except (OSError, ValueError, UnsafePathError):
                continue  # damaged: the manifest's sha256 check makes the stage redo it
            class_of(meta, meta_file)

    def publish_figures(self, stage: str, config_hash: str) -> list[str]:
        """Copy a finished stage's figures to <run_dir>/figures/ (atomically); their new paths."""
        m = self.manifest(stage, config_hash) or {}
        rel = self._rel(stage, config_hash)
        out = []
        for name in self.figure_names(stage, config_hash, m.get("figures", [])):
            for i, f in enumerate(self._figure_files(rel, name)):
                write_bytes(self.run_dir, f"figures/{f}", read_bytes(self.run_dir, f"{rel}/figures/{f}"))
                if i == 0:  # the listed figure; its vector twin travels with it
                    out.append(f"figures/{f}")
        return out
