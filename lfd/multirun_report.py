"""A multirun's failed jobs: each is recorded, its siblings run on, and the command names them at the end.

In a Hydra multirun a job that ends its process (``sys.exit``, an exception) makes the joblib launcher
abort the sweep: the parallel siblings are killed mid-stage (their run folders left without a summary)
and the later jobs never start; the basic launcher stops at the first failure too. So ``lfd -m`` makes a
report folder before Hydra starts (``LFD_JOB_REPORTS``, which the launcher's workers inherit); a job
that fails prints its one line as a single run does, writes it there (``<job number>.json``) and
returns. Once every job has run, the command prints one line naming the failed jobs and their folders
and exits with the first failure's code. A job that cannot reach the folder (a launcher that runs jobs
on other machines) ends its process as before: that launcher reports it.
"""

from __future__ import annotations

import json
import os
import shutil
import sys
import tempfile
import traceback
from pathlib import Path

ENV = "LFD_JOB_REPORTS"


def start() -> Path:
    """The report folder of this command's multirun (set in the environment the jobs inherit)."""
    d = Path(tempfile.mkdtemp(prefix="lfd_jobs_"))
    os.environ[ENV] = str(d)
    return d


def _folder() -> Path | None:
    d = os.environ.get(ENV)
    return Path(d) if d and Path(d).is_dir() else None


def this_job() -> tuple[int | None, Path | None]:
    """(the job's number, its folder) inside a Hydra multirun; (None, None) in a single run."""
    from hydra.core.hydra_config import HydraConfig
    from hydra.types import RunMode

    try:
        hc = HydraConfig.get()
    except ValueError:  # no Hydra app running (the Python API)
        return None, None
    if hc.mode != RunMode.MULTIRUN:
        return None, None
    return int(hc.job.num), Path(hc.runtime.output_dir)


def record(code: int, line: str, unexpected: bool = False) -> bool:
    """A job's failure (its one line already printed), recorded in the report folder: True, the job returns
    and its siblings run on. False (a single run, or no report folder reachable): end the process as before.
    ``unexpected``: an exception lfd did not expect, whose traceback is printed (a bug to report)."""
    num, job_dir = this_job()
    d = _folder()
    if d is None or num is None:
        return False
    if unexpected:
        traceback.print_exc()
    rec = {"job": num, "dir": str(job_dir), "error": line, "exit_code": code}
    (d / f"{num}.json").write_text(json.dumps(rec))
    return True


def finish(d: Path, n_jobs: int) -> int:
    """After the multirun: one line on stderr naming the failed jobs (none: nothing); the exit code (the
    first failed job's, 0 when none failed). Removes the report folder."""
    failed = []
    for f in d.glob("*.json"):
        try:
            failed.append(json.loads(f.read_text()))
        except (OSError, ValueError):
            continue
    discard(d)
    if not failed:
        return 0
    failed.sort(key=lambda r: r["job"])
    jobs = "; ".join(f"job {r['job']} ({r['dir']}): {r['error']}" for r in failed)
    which = f"all {n_jobs}" if len(failed) >= n_jobs else f"{len(failed)} of {n_jobs} (the others finished)"
    print(f"lfd: {which} multirun jobs failed: {jobs}", file=sys.stderr)
    return int(failed[0]["exit_code"]) or 1


def discard(d: Path) -> None:
    """Remove the report folder (the command ends, however it ends)."""
    shutil.rmtree(d, ignore_errors=True)
    os.environ.pop(ENV, None)
