"""What a running job shows: the job's prefix in a parallel multirun, progress over repeated calls.

Lines of a parallel multirun interleave; ``set_job_prefix`` puts ``[job N]`` (Hydra's job number)
before the pipeline's stage lines and before every logging line of that job process.
"""

from __future__ import annotations

import contextlib
import logging
from collections.abc import Callable

_PREFIX = [""]


def job_prefix() -> str:
    return _PREFIX[0]


def set_job_prefix(num: int | None) -> None:
    """``[job N] `` before this process's stage and logging lines (None: no prefix)."""
    _PREFIX[0] = "" if num is None else f"[job {num}] "
    if num is None:
        return
    for handler in logging.getLogger().handlers:
        fmt = handler.formatter
        if fmt is not None and not getattr(fmt, "_lfd_job", False):
            handler.setFormatter(_Prefixed(fmt))


def to_log_files(text: str) -> None:
    """``text`` (a stage line, the final table: printed, not logged) into the run's log files too (Hydra's
    ``<job>.log``), so that the log keeps the whole run."""
    files = [h for h in logging.getLogger().handlers if isinstance(h, logging.FileHandler)]
    if files:
        record = logging.LogRecord("lfd", logging.INFO, __file__, 0, text, None, None)
        for h in files:
            h.handle(record)


class _Prefixed(logging.Formatter):
    """A handler's own format with this job's prefix before each line."""

    _lfd_job = True

    def __init__(self, inner: logging.Formatter):
        super().__init__()
        self.inner = inner

    def format(self, record: logging.LogRecord) -> str:
        return "\n".join(_PREFIX[0] + line for line in self.inner.format(record).splitlines())


@contextlib.contextmanager
def calls_progress(obj, method: str, progress: Callable | None, desc: str, total: int | None):
    """A progress bar advanced by each call of ``obj.method`` inside the block (``progress`` as
    ``Context.progress``; None: no bar)."""
    if progress is None:
        yield
        return
    bar = progress(None, desc=desc, total=total)
    inner, own = getattr(obj, method), vars(obj).get(method)

    def counted(*args, **kwargs):
        out = inner(*args, **kwargs)
        bar.update(1)
        return out

    object.__setattr__(obj, method, counted)
    try:
        yield
    finally:
        if own is None:
            object.__delattr__(obj, method)  # the class's method again
        else:
            object.__setattr__(obj, method, own)
        bar.close()
