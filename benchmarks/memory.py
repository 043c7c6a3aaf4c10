"""Peak resident memory of a block of code: this process and every process it starts.

    with PeakRSS() as m:
        work()
    m.mb        # peak RSS during the block, MB, minus this process's RSS when the block started

This process's own peak is exact (Linux: VmHWM after resetting it through /proc/self/clear_refs);
child processes (trial pools) are sampled every ``interval`` s and added to this process's RSS at
the same instant, so a child's spike shorter than the interval can be missed. Without /proc (not
Linux) the figure is None.
"""

from __future__ import annotations

import os
import re
import threading
from pathlib import Path


def _status_kb(pid: int | str, key: str) -> int:
    try:
        m = re.search(rf"^{key}:\s+(\d+) kB", Path(f"/proc/{pid}/status").read_text(), re.M)
    except OSError:
        return 0
    return int(m.group(1)) if m else 0


def _descendants(pid: int) -> list[int]:
    out, todo = [], [pid]
    while todo:
        p = todo.pop()
        try:
            tasks = os.listdir(f"/proc/{p}/task")
        except OSError:
            continue
        for t in tasks:
            try:
                kids = [int(k) for k in Path(f"/proc/{p}/task/{t}/children").read_text().split()]
            except (OSError, ValueError):
                continue
            out += kids
            todo += kids
    return out


class PeakRSS:
    def __init__(self, interval: float = 0.02):
        self.interval = interval
        self.mb: float | None = None
        self._ok = Path("/proc/self/status").exists()

    def _sample(self) -> None:
        me = os.getpid()
        while not self._stop.wait(self.interval):
            total = _status_kb(me, "VmRSS") + sum(_status_kb(c, "VmRSS") for c in _descendants(me))
            self._tree_kb = max(self._tree_kb, total)

    def __enter__(self) -> PeakRSS:
        if not self._ok:
            return self
        try:  # "5": reset this process's peak RSS (VmHWM) to its current RSS
            Path("/proc/self/clear_refs").write_text("5")
        except OSError:
            pass
        self._start_kb = _status_kb("self", "VmRSS")
        self._tree_kb = 0
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._sample, daemon=True)
        self._thread.start()
        return self

    def __exit__(self, *exc) -> None:
        if not self._ok:
            return
        self._stop.set()
        self._thread.join()
        peak = max(_status_kb("self", "VmHWM"), self._tree_kb)
        self.mb = max(0.0, (peak - self._start_kb) / 1024)
