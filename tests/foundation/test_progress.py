"""What a running job shows: a bar over repeated calls (the placement rounds), the job prefix on
stage and logging lines of a multirun job."""

import io
import logging

from tqdm import tqdm

from lfd import progress
from lfd.pipeline import _print


class Rounds:
    def evaluate(self, x):
        return 2 * x


def test_a_bar_counts_the_calls_and_the_method_is_restored():
    buf = io.StringIO()
    bars = []

    def bar(it, desc, total):
        bars.append(tqdm(it, desc=desc, total=total, file=buf, disable=False, mininterval=0))
        return bars[-1]

    obj = Rounds()
    with progress.calls_progress(obj, "evaluate", bar, "placement rounds", 3):
        assert [obj.evaluate(i) for i in range(3)] == [0, 2, 4]
    assert bars[0].n == 3 and "placement rounds" in buf.getvalue() and "3/3" in buf.getvalue()
    assert "evaluate" not in vars(obj) and obj.evaluate(5) == 10
    with progress.calls_progress(obj, "evaluate", None, "placement rounds", 3):  # progress off: untouched
        assert "evaluate" not in vars(obj)


def test_job_prefix_on_stage_lines_and_log_lines(capsys):
    root = logging.getLogger()
    buf = io.StringIO()
    handler = logging.StreamHandler(buf)
    handler.setFormatter(logging.Formatter("[%(name)s] %(message)s"))
    root.addHandler(handler)
    level = root.level
    root.setLevel(logging.INFO)
    try:
        progress.set_job_prefix(3)
        _print("[lfd] demos        running ...\n\nstage  time")
        logging.getLogger("lfd.placement").info("grid: 9/9 feasible")
        progress.set_job_prefix(3)  # twice: one prefix
        logging.getLogger("lfd.placement").info("again")
    finally:
        progress.set_job_prefix(None)
        root.removeHandler(handler)
        root.setLevel(level)
    assert capsys.readouterr().out == "[job 3] [lfd] demos        running ...\n[job 3]\n[job 3] stage  time\n"
    assert buf.getvalue() == "[job 3] [lfd.placement] grid: 9/9 feasible\n[job 3] [lfd.placement] again\n"
    _print("[lfd] no job")
    assert capsys.readouterr().out == "[lfd] no job\n"


CHATTY = """
import logging
import numpy as np
from lfd.stage import StageResult
from lfd.registry import Params, register
from lfd.types import MarkerRecording


@register("demos", "chatty", Params)
class Chatty:
    def __init__(self, params):
        pass

    def __call__(self, ctx):
        logging.getLogger("lab.plugin").info("chatty: a line logged while the bar is drawn")
        rec = MarkerRecording("trial_00", np.arange(3.0), ["A"], np.zeros((3, 1, 3)))
        return StageResult({"recordings": [rec]}, {"n": 3})
"""


def _screen(raw: str) -> list[str]:
    """What a terminal shows after ``raw``: carriage returns, newlines, cursor-up (ESC [ A); the rest printed."""
    rows, r, c, i = [[]], 0, 0, 0
    while i < len(raw):
        if raw.startswith("\x1b[A", i):
            r, i = max(r - 1, 0), i + 3
            continue
        ch, i = raw[i], i + 1
        if ch == "\r":
            c = 0
        elif ch == "\n":
            r += 1
            rows += [[] for _ in range(r + 1 - len(rows))]
        else:
            row = rows[r]
            row += [" "] * (c + 1 - len(row))
            row[c], c = ch, c + 1
    return ["".join(row).rstrip() for row in rows]


def test_log_lines_and_stage_lines_stand_above_the_bars_on_a_terminal(tmp_path):
    # a real terminal (a pty with a size: tqdm draws nothing on a 0-column one); a plugin logs an INFO line
    # while the pipeline's bar is drawn: each line must be whole on the screen, no bar text beside it
    import fcntl
    import os
    import pty
    import select
    import struct
    import subprocess
    import sys
    import termios

    (tmp_path / "plugins").mkdir()
    (tmp_path / "plugins" / "chatty.py").write_text(CHATTY)
    master, slave = pty.openpty()
    fcntl.ioctl(slave, termios.TIOCSWINSZ, struct.pack("HHHH", 40, 100, 0, 0))
    exe = os.path.join(os.path.dirname(sys.executable), "lfd")
    p = subprocess.Popen([exe, "demos=chatty", "stages=[demos]", "run_dir=out"], cwd=tmp_path, stdin=slave,
                         stdout=slave, stderr=slave, close_fds=True)  # fmt: skip
    os.close(slave)
    raw = b""
    while True:
        ready, _, _ = select.select([master], [], [], 120)
        try:
            chunk = os.read(master, 65536) if ready else b""
        except OSError:  # the child closed the terminal
            chunk = b""
        if not chunk:
            break
        raw += chunk
    os.close(master)
    assert p.wait(timeout=60) == 0, raw.decode(errors="replace")[-2000:]
    text = raw.decode(errors="replace")
    assert "stage/s" in text  # the bar was drawn
    screen = _screen(text)
    logged = [ln for ln in screen if "chatty: a line logged" in ln]
    assert len(logged) == 1 and logged[0].endswith("- chatty: a line logged while the bar is drawn"), screen
    assert "[lfd] demos        done in" in "\n".join(screen)
    for ln in screen:
        if "[lfd] demos" in ln or "chatty:" in ln:
            assert "|" not in ln and "stage/s" not in ln, ln  # no bar fragment on a message's line
