"""``os._exit`` called by a plugin ends its stage in one line, not the ``lfd`` process with no message.

``os._exit(0)`` skips every handler: called inside a stage it would end the command with exit code 0, the
stage unfinished and nothing said. In the ``lfd`` command's processes (the command and its multirun jobs;
not the Python API, whose process is the user's) :func:`install` replaces ``os._exit``. Called from a
plugin's own module (a plugin file, ``registry.PLUGIN_MODULE_PREFIX``) in the main thread it raises
:class:`PluginExit`, a ``SystemExit``: the stage's handler and the plugin import's handler name it as they
name ``sys.exit`` (the stage did not finish, nothing of it is stored, the finished stages are kept). From
a plugin's thread, where no stage can be ended, it says so in one line on stderr and ends the process with
a nonzero code (its own, or 1 for 0). Every other caller (multiprocessing's forked children end with
``os._exit``, so does lfd itself when a plugin's thread is left running) gets the real one.

Not covered (docs/safety.md): ``posix._exit`` or libc's ``_exit`` called directly, a signal a plugin sends
itself, a crash in native code.
"""

from __future__ import annotations

import os
import sys
import threading

from lfd.registry import PLUGIN_MODULE_PREFIX

_REAL = os._exit


class PluginExit(SystemExit):
    """``os._exit(code)`` called by a plugin in the main thread, turned into an exception."""

    call = "os._exit"


def _guarded_exit(code: int) -> None:
    caller = sys._getframe(1).f_globals.get("__name__", "")
    if not str(caller).startswith(PLUGIN_MODULE_PREFIX):
        _REAL(code)
    if threading.current_thread() is threading.main_thread():
        raise PluginExit(code)
    print(
        f"lfd: a plugin's thread ({threading.current_thread().name}, module {caller}) called os._exit({code!r}); "
        f"the run did not finish",
        file=sys.stderr,
        flush=True,
    )
    sys.stdout.flush()
    _REAL(code if isinstance(code, int) and code != 0 else 1)


def install() -> None:
    """Replace ``os._exit`` in this process (idempotent)."""
    os._exit = _guarded_exit
