"""Whose folder is a run directory, and claiming one for a run.

* ``.lfd-run.json``, the run marker, says a folder is an lfd run (written when lfd first claims a
  folder; it records the config key of the run whose summary.json and report.* are there).  A run
  directory from before the marker existed counts as lfd's if it holds a readable
  ``artefacts/<stage>/<hash>/stage.json``; it gets its marker on the next claim.
* lfd writes only into a folder that does not exist yet, an empty one, one Hydra just made for
  this job (``.hydra/``, ``*.log``) or an lfd run; any other folder is refused.
* A claimed run holds its lock (``lfd.run_lock``) while it writes.
"""

from __future__ import annotations

import contextlib
import errno
import hashlib
import json
import os
import re
import tempfile
import time
from collections.abc import Iterator
from pathlib import Path

from lfd.artefacts import MANIFEST, ArtefactStore
from lfd.errors import ConfigError
from lfd.run_lock import LOCK, RunDirError, acquire, now, release
from lfd.safe_io import inside, write_bytes

MARKER = ".lfd-run.json"
HYDRA_LOG = "app.log"  # the job log Hydra writes into its folder (the job is lfd.app)
_DATE_TIME = re.compile(r"\d{4}-\d{2}-\d{2}/\d{2}-\d{2}-\d{2}")  # Hydra's outputs/<date>/<time> (conf/config.yaml)
# lfd's lock, and what Hydra writes into a job's folder before lfd runs: not a user's files
_NOT_FOREIGN = (".hydra", LOCK)


# -- ownership -------------------------------------------------------------------------------------------


def read_marker(run_dir: Path) -> dict | None:
    try:
        m = json.loads((Path(run_dir) / MARKER).read_text())
    except (OSError, ValueError):
        return None
    return m if isinstance(m, dict) and m.get("lfd") == "run" else None


def _has_stage_results(run_dir: Path) -> bool:
    """A run directory written before the marker existed: a finished stage's manifest."""
    for m in sorted(Path(run_dir).glob(f"artefacts/*/*/{MANIFEST}"))[:20]:
        try:
            d = json.loads(m.read_text())
        except (OSError, ValueError):
            continue
        if isinstance(d, dict) and "config_hash" in d and "files" in d:
            return True
    return False


def is_lfd_run(run_dir: Path) -> bool:
    return read_marker(run_dir) is not None or _has_stage_results(run_dir)


def foreign_entries(run_dir: Path, job_dir: Path | None = None) -> list[str]:
    """Names in ``run_dir`` that are neither lfd's nor what Hydra writes for its job (``job_dir``: the
    folder Hydra made for this very job, when it lies inside ``run_dir``)."""
    job = Path(job_dir).resolve() if job_dir is not None else None
    return sorted(
        p.name
        for p in Path(run_dir).iterdir()
        if p.name not in _NOT_FOREIGN
        and not (p.suffix == ".log" and p.is_file())
        and not (job is not None and (p.resolve() == job or p.resolve() in job.parents))
    )


def check_run_dir(run_dir: Path, job_dir: Path | None = None) -> None:
    """Refuse a run_dir that is a file or a folder of somebody else's files (ConfigError)."""
    d = Path(run_dir)
    if d.exists() and not d.is_dir():
        raise ConfigError(f"config error: run_dir={d}: is a file, expected a folder (new, empty or an lfd run)")
    for parent in d.parents:
        if parent.exists() and not parent.is_dir():
            raise ConfigError(f"config error: run_dir={d}: {parent} is a file, not a folder")
    if d.is_dir() and not is_lfd_run(d):
        found = foreign_entries(d, job_dir)
        if found:
            shown = ", ".join(found[:5]) + (f" and {len(found) - 5} more" if len(found) > 5 else "")
            raise ConfigError(
                f"config error: run_dir={d}: an existing folder that is not an lfd run (holds {shown}); "
                f"lfd writes only into a new or empty folder or an lfd run (with {MARKER})"
            )


def check_before_hydra(d: Path, setting: str) -> None:
    """Before Hydra writes its ``.hydra/`` and log into ``d``: a new or empty folder, or an lfd run."""
    d = Path(d).expanduser()
    if d.exists() and not d.is_dir():
        raise ConfigError(f"config error: {setting}={d}: is a file, expected a folder (new, empty or an lfd run)")
    found = (
        sorted(p.name for p in d.iterdir() if not p.name.startswith(LOCK)) if d.is_dir() and not is_lfd_run(d) else []
    )
    if found:
        shown = ", ".join(found[:5]) + (f" and {len(found) - 5} more" if len(found) > 5 else "")
        raise ConfigError(
            f"config error: {setting}={d}: an existing folder that is not an lfd run (holds {shown}); "
            f"Hydra would write its .hydra/ and log there: use a new or empty folder or an lfd run"
        )


def hydra_folder(given: dict[str, str], multirun: bool, run_dirs: list) -> list[str]:
    """Before Hydra writes anything: one folder per job of a multirun, and the folder Hydra writes
    ``.hydra/`` into is new, empty or an lfd run. ``given``: the ``hydra.run.dir``/``hydra.sweep.dir``
    of the command line; ``run_dirs``: each job's run_dir. Returns the Hydra overrides that put Hydra's
    own record of this command into ``run_dir`` (``hydra_record``), or none."""
    if multirun:
        dirs = [str(Path(d).expanduser().resolve()) for d in run_dirs if d]
        if len(set(dirs)) < len(dirs) or (dirs and len(dirs) < len(run_dirs)):
            raise ConfigError(
                f"config error: run_dir={run_dirs[0]}: a multirun of {len(run_dirs)} jobs would write "
                f"one folder; leave run_dir out (each job gets its own under hydra.sweep.dir) "
                f"or sweep it too (run_dir=A,B,...)"
            )
        return []
    if "hydra.run.dir" in given:
        check_before_hydra(Path(given["hydra.run.dir"]), "hydra.run.dir")
        if run_dirs[0]:  # Hydra's folder elsewhere (or inside run_dir): run_dir itself is checked now too
            check_run_dir(Path(run_dirs[0]).expanduser(), Path(given["hydra.run.dir"]).expanduser())
    elif run_dirs[0]:
        d = Path(run_dirs[0]).expanduser()
        check_run_dir(d)
        if not set(str(d)) & set("'\"${}\\"):  # a path an override can quote; else Hydra's outputs/ as ever
            check_writable(d)
            return hydra_record(d)
    return []


def hydra_record(run_dir: Path) -> list[str]:
    """Hydra's folder for a ``run_dir=`` run is the run folder itself: its log appends to ``<run_dir>/app.log``
    and each command's composed config goes to its own ``.hydra/<date>_<time>/`` (a later command, resumed
    or refused, never rewrites an earlier one's), and nothing is left in ``outputs/`` of the current folder."""
    d = Path(run_dir)
    for name in (".hydra", HYDRA_LOG):  # Hydra writes these itself, not through lfd.safe_io: no planted links
        inside(d, name, "Hydra's record")
    stamp = time.strftime("%Y-%m-%d_%H-%M-%S")
    sub, n = stamp, 1
    while os.path.lexists(d / ".hydra" / sub):
        sub, n = f"{stamp}_{n}", n + 1
    return [f"hydra.run.dir='{d}'", f"hydra.output_subdir='.hydra/{sub}'"]


def probe_write(folder: Path) -> None:
    """Create ``folder`` and write (and remove) a probe file there; OSError if it cannot be written."""
    folder.mkdir(parents=True, exist_ok=True)
    fd, probe = tempfile.mkstemp(dir=folder, prefix=".lfd-probe.")
    os.close(fd)
    os.unlink(probe)


def check_writable(run_dir: Path) -> None:
    """Create ``run_dir`` and write a probe file there, before any stage computes."""
    d = Path(run_dir)
    try:
        probe_write(d)
    except OSError as e:
        raise RunDirError(
            f"run_dir={d}: not writable ({e.strerror or e}); choose a folder you can write (run_dir=PATH)"
        ) from None


def write_marker(run_dir: Path, config_key: str | None) -> None:
    """Mark ``run_dir`` as lfd's; ``config_key``: the config its top-level files now belong to."""
    old = read_marker(run_dir) or {}
    new = {
        "lfd": "run",
        "format": 1,
        "created": old.get("created") or now(),
        "config_key": config_key if config_key is not None else old.get("config_key"),
    }
    if new != old:
        write_bytes(run_dir, MARKER, json.dumps(new, indent=1).encode())


def finished_with_other_config(run_dir: Path, key: str, hashes: dict[str, str]) -> bool:
    """True if ``run_dir`` holds a finished run (summary.json) of a config other than ``key``.

    A run from before the marker recorded config keys: the same config if the summary names the
    same result (config hash) for every stage in ``hashes``.
    """
    p = Path(run_dir) / "summary.json"
    if not p.is_file():
        return False
    recorded = (read_marker(run_dir) or {}).get("config_key")
    if recorded is not None:
        return recorded != key
    try:
        stages = json.loads(p.read_text())["stages"]
        return any(stages[s]["config_hash"] != h for s, h in hashes.items())
    except (OSError, ValueError, KeyError, TypeError):
        return True


def latest_run(root: Path, exclude: Path) -> Path | None:
    """The newest lfd run directly at ``root/<date>/<time>`` (Hydra's layout), other than ``exclude``;
    ``root`` is lfd's default outputs folder (the caller never passes a folder the user named)."""
    root = Path(root)
    runs = [
        p
        for p in root.glob("*/*")
        if p.is_dir()
        and not p.is_symlink()
        and p.resolve() != Path(exclude).resolve()
        and _DATE_TIME.fullmatch(f"{p.parent.name}/{p.name}")
        and is_lfd_run(p)
    ]
    return max(runs, key=lambda p: p.stat().st_mtime) if runs else None


# -- the claim ----------------------------------------------------------------------------------------------


@contextlib.contextmanager
def claim(run_dir: Path, config_key: str | None, job_dir: Path | None = None) -> Iterator[Path]:
    """Use ``run_dir`` for one run: refuse foreign folders, check it is writable, hold its lock.

    On success the marker records ``config_key`` as the config its top-level files belong to.
    """
    d = Path(run_dir)
    check_run_dir(d, job_dir)
    check_writable(d)
    me = acquire(d)
    try:
        write_marker(d, None)
        yield d
        write_marker(d, config_key)
    finally:
        release(d, me)


# -- one-line messages -----------------------------------------------------------------------------------

_OS_ERRORS = {
    errno.ENOSPC: "no space left on the device",
    errno.EDQUOT: "disk quota exceeded",
    errno.EROFS: "read-only file system",
    errno.EACCES: "permission denied",
    errno.EPERM: "not permitted",
    errno.ENOTDIR: "a part of the path is a file, not a folder",
    errno.EISDIR: "is a folder, not a file",
    errno.EFBIG: "file too large for the file system (or the process's file size limit)",
}


def os_error_line(e: OSError) -> str | None:
    """One line for the file-system errors a user fixes (full disk, permissions); None for others."""
    if e.errno not in _OS_ERRORS:
        return None
    where = e.filename or "the run directory"
    return (
        f"{where}: {_OS_ERRORS[e.errno]}; finished stages are kept: "
        f"free space or fix the permissions, then run the same command again"
    )


def interrupted_line(run_dir: Path | None, finished: list[str], wanted: list[str]) -> str:
    if run_dir is None:
        return "interrupted before any stage ran"
    done = ", ".join(finished) or "none"
    left = [s for s in wanted if s not in finished]
    return (
        f"interrupted; finished stages: {done}; not finished: {', '.join(left) or 'none'}; "
        f"resume with run_dir={run_dir} (finished stages are reused)"
    )


def config_key(dumped: dict) -> str:
    """A digest of a run's whole config (as the caller dumped it, without where/how it runs)."""
    return hashlib.sha256(json.dumps(dumped, sort_keys=True, default=str).encode()).hexdigest()[:16]


def finished_stages(run_dir: Path, hashes: dict[str, str]) -> list[str]:
    """Which of the stages (name -> config hash) have a complete result in ``run_dir``."""
    store = ArtefactStore(run_dir)
    return [s for s, h in hashes.items() if store.is_done(s, h)]
