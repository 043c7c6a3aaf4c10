"""A per-call time limit on plugin code in the stage's own process: ``LFD_PLUGIN_TIMEOUT_S`` (default 3600 s;
0: no limit).

A plugin method that never returns (an endless loop in ``process``) would block its stage for ever. The
methods lfd calls once per stage on a plugin's object (a filter's ``process``, a regressor's ``fit`` and
``predict``, a cost's ``bind``, a calibration's ``__call__``, a base optimiser's ``optimise``) run under a
real-time timer (``SIGALRM``); past the limit the call raises :class:`PluginTimeout`, one line naming the
plugin, the method and the limit, and the stage ends unfinished (nothing of it is stored; finished stages
are kept). The timer needs the main thread of a POSIX process, where the ``lfd`` command and its multirun
jobs run their stages; in another thread, on Windows, inside a timer someone else set, and for the
per-step methods (a controller's or an adaptation's ``__call__``, called a thousand times a simulated
second) there is no limit. Code that does not come back to Python (one long call into a C extension) is
stopped when it does.
"""

from __future__ import annotations

import contextlib
import math
import os
import signal
import threading

from lfd.errors import InputError

ENV = "LFD_PLUGIN_TIMEOUT_S"
DEFAULT_S = 3600.0


class PluginTimeout(InputError):
    """A plugin's method ran past the per-call limit."""


def limit_s() -> float:
    """The per-call limit in seconds (0: none), from ``LFD_PLUGIN_TIMEOUT_S``."""
    text = os.environ.get(ENV, "").strip()
    try:
        s = float(text) if text else DEFAULT_S
    except ValueError:
        s = math.nan
    if not (math.isfinite(s) and s >= 0):
        raise InputError(f"{ENV}={text!r}: expected a number of seconds >= 0 (0: no limit)")
    return s


@contextlib.contextmanager
def deadline(entry, method: str):
    """Run the body under the per-call limit, where a timer can be armed (see the module docstring)."""
    s = limit_s()
    if not (
        s > 0
        and hasattr(signal, "setitimer")
        and threading.current_thread() is threading.main_thread()
        and signal.getitimer(signal.ITIMER_REAL)[0] == 0
    ):
        yield
        return

    def expired(signum, frame):
        raise PluginTimeout(
            f"plugin {entry.origin}: {entry.kind} {entry.name!r}: {method} ran past {s:g} s, the per-call limit "
            f"on plugin code ({ENV}); the stage did not finish and nothing of it was stored"
        )

    previous = signal.signal(signal.SIGALRM, expired)
    signal.setitimer(signal.ITIMER_REAL, s)
    try:
        yield
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, previous)
