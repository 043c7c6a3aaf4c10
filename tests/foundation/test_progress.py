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
