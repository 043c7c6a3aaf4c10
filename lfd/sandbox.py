"""Run a function in a forked child bounded in wall time and address space.

For native code that may crash, hang or allocate without bound on bad input (ezc3d on a corrupt
C3D file): whatever happens in the child comes back as one :class:`ChildFailed` line, never a crash
of this process. POSIX only (``can_fork``).
"""

from __future__ import annotations

import os
import pickle
import resource
import select
import signal
import time


class ChildFailed(Exception):
    """The child died (signal), ran out of time or memory, or raised: ``str`` says which."""


def _vm_size() -> int:
    try:
        with open("/proc/self/status") as f:
            for line in f:
                if line.startswith("VmSize:"):
                    return int(line.split()[1]) * 1024
    except OSError:
        pass
    return 0


def can_fork() -> bool:
    return hasattr(os, "fork") and os.name == "posix"


def run_bounded(fn, args: tuple, timeout_s: float, extra_memory: int):
    """``fn(*args)`` in a forked child with ``timeout_s`` of wall time and the address space limited
    to the parent's current size + ``extra_memory`` bytes; returns its (picklable) result.

    Raises ChildFailed with a one-line reason when the child is killed by a signal (a crash),
    runs out of time (killed), or raises (the exception's type and first line; MemoryError when the
    address-space limit stopped an allocation).
    """
    r, w = os.pipe()
    pid = os.fork()
    if pid == 0:  # child: never return into the caller's stack
        code = 0
        try:
            os.close(r)
            # what the child says goes through the pipe only: no C++ chatter, no faulthandler dump
            # on a crash (the parent reports it in one line)
            try:
                import faulthandler

                faulthandler.disable()
                null = os.open(os.devnull, os.O_WRONLY)
                os.dup2(null, 1)
                os.dup2(null, 2)
            except OSError:
                pass
            try:
                soft, hard = resource.getrlimit(resource.RLIMIT_AS)
                cap = _vm_size() + int(extra_memory)
                if soft != resource.RLIM_INFINITY:
                    cap = min(cap, soft)
                if hard != resource.RLIM_INFINITY:
                    cap = min(cap, hard)
                if cap > 0:
                    resource.setrlimit(resource.RLIMIT_AS, (cap, hard))
            except (ValueError, OSError):
                pass
            try:
                out = ("ok", fn(*args))
            except BaseException as e:  # noqa: BLE001 - everything goes back to the parent
                msg = str(e).splitlines()[0] if str(e) else ""
                out = ("error", f"{type(e).__name__}: {msg}" if msg else type(e).__name__)
            try:
                data = pickle.dumps(out, protocol=pickle.HIGHEST_PROTOCOL)
            except BaseException as e:  # noqa: BLE001
                data = pickle.dumps(("error", f"{type(e).__name__} while returning the result"))
            view = memoryview(data)
            while view:
                view = view[os.write(w, view) :]
        except BaseException:  # noqa: BLE001
            code = 1
        finally:
            os._exit(code)
    os.close(w)
    chunks: list[bytes] = []
    deadline = time.monotonic() + timeout_s
    try:
        while True:
            left = deadline - time.monotonic()
            if left <= 0:
                os.kill(pid, signal.SIGKILL)
                os.waitpid(pid, 0)
                pid = 0
                raise ChildFailed(f"did not finish within {timeout_s:.0f} s (killed)")
            ready, _, _ = select.select([r], [], [], min(left, 1.0))
            if not ready:
                continue
            b = os.read(r, 1 << 20)
            if not b:
                break
            chunks.append(b)
    except BaseException:
        if pid:
            try:
                os.kill(pid, signal.SIGKILL)
                os.waitpid(pid, 0)
            except OSError:
                pass
            pid = 0
        raise
    finally:
        os.close(r)
        if pid:
            _, status = os.waitpid(pid, 0)
            pid = 0
            if os.WIFSIGNALED(status):
                sig = os.WTERMSIG(status)
                try:
                    name = signal.Signals(sig).name
                except ValueError:
                    name = str(sig)
                raise ChildFailed(f"crashed ({name})")
    if not chunks:
        raise ChildFailed("died without a result")
    kind, value = pickle.loads(b"".join(chunks))
    if kind != "ok":
        raise ChildFailed(value)
    return value
