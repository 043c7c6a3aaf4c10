"""Folders lfd generates files into (synthetic demos): which files in them are lfd's.

Such a folder carries a mark file; lfd replaces there only the files its manifest lists and refuses
a folder holding anything else.
"""

from __future__ import annotations

import json
from pathlib import Path

from lfd.errors import ConfigError, LfdError
from lfd.safe_io import read_bytes, sha256


def owned_files(folder: Path, mark: str, manifest: str, damaged_too: bool = False) -> dict[str, str] | None:
    """The files in ``folder`` that lfd wrote, name -> sha256 (None: not a folder lfd generated files into).

    Ours: ``folder`` carries the file ``mark``, or (written before marks existed) an lfd manifest
    (JSON with ``generator_version`` and ``files``); then the files the manifest lists *whose bytes
    still have the sha256 it records* (a manifest is no proof of ownership: anyone can write one),
    the manifest and the mark are lfd's, nothing else. ``damaged_too``: the listed files whatever their
    bytes (a folder lfd named itself, in its cache: a damaged file there is lfd's to replace).
    """
    try:
        man = json.loads(read_bytes(folder, manifest, limit=1 << 24))
    except (OSError, ValueError, LfdError):
        man = None
    listed = man["files"] if isinstance(man, dict) and isinstance(man.get("files"), dict) else {}
    if not ((Path(folder) / mark).is_file() or (isinstance(man, dict) and "generator_version" in man)):
        return None
    out = {}
    for name, sha in listed.items():
        try:
            if (
                isinstance(name, str)
                and Path(name).name == name
                and isinstance(sha, str)
                and (damaged_too or sha256(read_bytes(folder, name)) == sha)
            ):
                out[name] = sha
        except (OSError, LfdError):
            continue
    return out | {n: "" for n in (manifest, mark) if not (Path(folder) / n).is_symlink()}


def check_owned_folder(folder: Path, mark: str, manifest: str, setting: str, damaged_too: bool = False) -> None:
    """Refuse (ConfigError) to write into an existing ``folder`` holding files lfd did not write."""
    folder = Path(folder)
    if folder.exists() and not folder.is_dir():
        raise ConfigError(f"config error: {setting}={folder}: is a file, expected a folder")
    if not folder.is_dir():
        return
    foreign = sorted({p.name for p in folder.iterdir()} - set(owned_files(folder, mark, manifest, damaged_too) or {}))
    if foreign:
        shown = ", ".join(foreign[:5]) + (f" and {len(foreign) - 5} more" if len(foreign) > 5 else "")
        raise ConfigError(
            f"config error: {setting}={folder}: holds files lfd did not write ({shown}); "
            f"lfd writes there only if the folder is new, empty or one it made (with {mark})"
        )
