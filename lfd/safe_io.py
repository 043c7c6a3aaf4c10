"""Reading and writing files inside a folder lfd writes into (a run folder, the cache, demos.output_dir,
an ``--out`` folder), so that nothing planted in that folder can turn a write or a read against its user.

* A file is named by a relative name inside its folder (``figures/a.png``), never by a path: an
  absolute name, an empty part or ``..`` is refused, and so is a symlink at any part below the folder
  (a planted ``figures -> ~/victim`` or ``report.md -> ~/.bashrc``). The folder itself may be a
  symlink: the user chose it.
* Every write goes to a temporary name in the same folder first and is renamed into place, so a killed
  process never leaves a half-written file under a real name, and a rename replaces a name rather than
  writing through it.
* ``OutFolder``: a folder the user named (``--out``) may hold their own files. lfd records the sha256 of
  every file it writes there (``.lfd-written.json``) and replaces a file only while its bytes are still
  the ones it wrote; anything else is refused in one line.

The checks look at the folder when a file is opened; a second process racing to plant a symlink in
between is outside what they guard against (docs/safety.md).
"""

from __future__ import annotations

import hashlib
import json
import os
import tempfile
from pathlib import Path, PurePosixPath

from lfd.errors import InputError

LEDGER = ".lfd-written.json"  # in an --out folder: name -> sha256 of what lfd wrote there


class UnsafePathError(InputError):
    """A name that leaves its folder, or a symlink planted where lfd reads or writes."""

    exit_code = 2


def sha256(data: bytes) -> str:
    return hashlib.sha256(data).hexdigest()


def _read_umask() -> int:
    old = os.umask(0o022)
    os.umask(old)
    return old


# mkstemp creates files 0600; lfd's files get the mode any file the user creates gets
FILE_MODE = 0o666 & ~_read_umask()


def inside(root: str | Path, name: str | os.PathLike, what: str = "file") -> Path:
    """``root/name`` after checking ``name`` stays inside ``root`` and crosses no symlink there."""
    text = os.fspath(name)
    if not isinstance(text, str) or not text:
        raise UnsafePathError(f"{root}: {what} name {name!r} is not a name inside the folder")
    rel = PurePosixPath(text.replace(os.sep, "/"))
    if rel.is_absolute() or any(p in ("..", ".", "") for p in text.replace(os.sep, "/").split("/")):
        raise UnsafePathError(
            f"{root}: {what} {text!r} is not a name inside the folder (absolute or with '..'); refusing to use it"
        )
    p = Path(root)
    for part in rel.parts:
        p = p / part
        if p.is_symlink():
            raise UnsafePathError(
                f"{p}: is a symlink (to {os.readlink(p)}); lfd reads and writes only real files "
                f"inside {root}, remove the link"
            )
    return p


def ensure_folders(root: str | Path, p: Path) -> None:
    """Create the folders between ``root`` and ``p`` (``root`` itself too), refusing symlinks among them."""
    root = Path(root)
    root.mkdir(parents=True, exist_ok=True)
    for parent in reversed(p.relative_to(root).parents[:-1]):
        d = root / parent
        if d.is_symlink() or (d.exists() and not d.is_dir()):
            raise UnsafePathError(f"{d}: is {'a symlink' if d.is_symlink() else 'a file'}; expected a folder lfd made")
        d.mkdir(exist_ok=True)


def atomic_write(path: str | Path, data: bytes) -> None:
    """Write ``data`` to a temporary name beside ``path``, then rename it onto ``path`` (no checks:
    ``write_bytes`` is the checked form)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "wb") as f:
            f.write(data)
            f.flush()
            os.fsync(f.fileno())
        os.chmod(tmp, FILE_MODE)
        os.replace(tmp, path)
    except BaseException as e:
        Path(tmp).unlink(missing_ok=True)
        if isinstance(e, OSError) and not e.filename:  # name the file (a full disk says nothing else)
            raise OSError(e.errno, e.strerror, str(path)) from e
        raise


def write_bytes(root: str | Path, name: str, data: bytes) -> Path:
    """Write ``root/name`` atomically, refusing a name that leaves ``root`` or crosses a symlink."""
    p = inside(root, name)
    ensure_folders(root, p)
    if p.exists() and not p.is_file():
        raise UnsafePathError(f"{p}: is a folder or device, not a file lfd wrote; refusing to replace it")
    atomic_write(p, data)
    return p


def write_text(root: str | Path, name: str, text: str) -> Path:
    return write_bytes(root, name, text.encode())


def read_bytes(root: str | Path, name: str, limit: int | None = None) -> bytes:
    """The bytes of ``root/name`` (a regular file inside ``root``, at most ``limit`` bytes)."""
    p = inside(root, name)
    try:
        fd = os.open(p, os.O_RDONLY | getattr(os, "O_NOFOLLOW", 0))
    except OSError as e:
        if e.filename is None:
            e.filename = str(p)
        raise
    with os.fdopen(fd, "rb") as f:
        st = os.fstat(f.fileno())
        if not _regular(st.st_mode):
            raise UnsafePathError(f"{p}: not a regular file; refusing to read it")
        if limit is not None and st.st_size > limit:
            raise UnsafePathError(f"{p}: {st.st_size} bytes, more than the {limit} lfd reads from such a file")
        return f.read()


def _regular(mode: int) -> bool:
    import stat

    return stat.S_ISREG(mode)


def remove_if_ours(root: str | Path, name: str, sha: str) -> bool:
    """Delete ``root/name`` only if it is a regular file whose bytes have sha256 ``sha`` (what lfd wrote)."""
    try:
        p = inside(root, name)
        if not p.is_file() or sha256(read_bytes(root, name)) != sha:
            return False
    except (OSError, UnsafePathError):
        return False
    p.unlink(missing_ok=True)
    return True


class OutFolder:
    """A user-named output folder: lfd writes there only new names or files whose bytes it wrote."""

    def __init__(self, root: str | Path, setting: str = "--out"):
        self.root, self.setting = Path(root), setting
        if self.root.exists() and not self.root.is_dir():
            raise InputError(f"{setting} {self.root}: is a file, expected a folder")
        try:
            led = json.loads(read_bytes(self.root, LEDGER, limit=1 << 22)) if (self.root / LEDGER).exists() else {}
        except (OSError, ValueError, UnsafePathError):
            led = {}
        self.ledger: dict[str, str] = (
            {k: v for k, v in led.items() if isinstance(v, str)} if isinstance(led, dict) else {}
        )

    def check(self, name: str) -> Path:
        """``root/name`` if lfd may write it: new, or holding the bytes lfd wrote there last."""
        p = inside(self.root, name)
        if p.exists():
            ours = p.is_file() and self.ledger.get(name) == sha256(p.read_bytes())
            if not ours:
                raise InputError(
                    f"{self.setting} {self.root}: {name} exists and lfd did not write it (or it was "
                    f"changed since); refusing to overwrite it: move it or choose another {self.setting}"
                )
        return p

    def check_all(self, names, patterns=()) -> None:
        """``check`` every name lfd may write here, and every existing file matching ``patterns``, before
        writing any (a refusal leaves the folder as it was)."""
        found = {p.name for pat in patterns for p in self.root.glob(pat)} if self.root.is_dir() else set()
        for name in sorted(set(names) | found):
            self.check(name)

    def adopt(self, paths) -> None:
        """Record the files lfd has just written here (by a writer that takes a path) as lfd's."""
        for p in paths:
            p = Path(p)
            if p.parent.resolve() == self.root.resolve() and p.is_file() and not p.is_symlink():
                self.ledger[p.name] = sha256(p.read_bytes())
        atomic_write(self.root / LEDGER, json.dumps(self.ledger, indent=1, sort_keys=True).encode())

    def write_bytes(self, name: str, data: bytes) -> Path:
        self.check(name)
        p = write_bytes(self.root, name, data)
        self.ledger[name] = sha256(data)
        atomic_write(self.root / LEDGER, json.dumps(self.ledger, indent=1, sort_keys=True).encode())
        return p

    def write_text(self, name: str, text: str) -> Path:
        return self.write_bytes(name, text.encode())
