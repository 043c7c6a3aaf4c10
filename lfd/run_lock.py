"""Who is writing into a run directory now: its lock.

``.lfd-lock`` holds the pid, host and start time of the one process writing into the run; a second
process is refused while that one is alive; a lock whose process is gone (killed) is taken over, so
a killed run can be resumed.
"""

from __future__ import annotations

import contextlib
import json
import os
import socket
import time
from pathlib import Path

from lfd.errors import LfdError

LOCK = ".lfd-lock"


class RunDirError(LfdError):
    """The run directory cannot be used (another process holds it, it is not writable, ...)."""

    exit_code = 2


def now() -> str:
    return time.strftime("%Y-%m-%dT%H:%M:%S%z")


def _proc_start(pid: int) -> str | None:
    """The kernel's start time of ``pid`` (tells a live holder from a new process with its pid)."""
    try:
        stat = Path(f"/proc/{pid}/stat").read_text()
    except OSError:
        return None
    return stat.rsplit(")", 1)[1].split()[19]


def _alive(holder: dict) -> bool:
    if holder.get("host") != socket.gethostname():
        return True  # cannot look at another machine's processes
    pid = holder.get("pid")
    if not isinstance(pid, int) or pid <= 0 or pid == os.getpid():
        return False
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        pass
    start = _proc_start(pid)
    return start is None or holder.get("proc_start") in (None, start)


def _read_lock(p: Path) -> dict | None:
    try:
        d = json.loads(p.read_text())
    except (OSError, ValueError):
        return None
    return d if isinstance(d, dict) else None


def acquire(run_dir: Path) -> dict:
    """Take ``run_dir``'s lock; RunDirError naming the holder if a live process has it."""
    p = Path(run_dir) / LOCK
    me = {"pid": os.getpid(), "host": socket.gethostname(), "started": now(), "proc_start": _proc_start(os.getpid())}
    for _ in range(5):
        try:
            fd = os.open(p, os.O_CREAT | os.O_EXCL | os.O_WRONLY, 0o666)
        except FileExistsError:
            holder = _read_lock(p)
            if holder is None:  # being written this instant, or garbage: garbage once it is old
                if time.time() - _mtime(p) < 5.0:
                    time.sleep(0.2)
                    continue
            elif _alive(holder):
                raise RunDirError(
                    f"run_dir={run_dir}: another lfd (pid {holder.get('pid')} on {holder.get('host')}, "
                    f"since {holder.get('started')}) is writing into it; wait for it to finish or "
                    f"use another run_dir (if that process is gone, delete {p})"
                ) from None
            # stale: move it aside (only one taker wins the rename), then try again
            aside = p.with_name(f"{LOCK}.stale-{os.getpid()}")
            with contextlib.suppress(FileNotFoundError):
                os.rename(p, aside)
                if holder is not None and _read_lock(aside) != holder:  # a live taker's lock: give it back
                    with contextlib.suppress(FileExistsError):
                        os.link(aside, p)
                aside.unlink(missing_ok=True)
            continue
        with os.fdopen(fd, "w") as f:
            json.dump(me, f)
        return me
    raise RunDirError(f"run_dir={run_dir}: could not take its lock {p}")


def _mtime(p: Path) -> float:
    try:
        return p.stat().st_mtime
    except OSError:
        return 0.0


def release(run_dir: Path, me: dict) -> None:
    p = Path(run_dir) / LOCK
    if _read_lock(p) == me:
        p.unlink(missing_ok=True)
