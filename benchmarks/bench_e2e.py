"""The end-to-end default run: ``lfd`` with its defaults in a temporary folder, timed from outside.

1. demos generated: a fresh ``cache_dir`` (the synthetic world simulates and records every trial);
2. demos cached: the same command again (a new Hydra run directory, the same ``cache_dir``).

Targets (the "peer" column, peer_name "target"): 180 s and 90 s. Wall time of the whole
``lfd`` process (start-up, imports, every stage, report); its own peak memory is reported in the
notes (RUSAGE_CHILDREN), since the harness's peak-MB column is this small parent process.

If some stage's module does not exist yet, the run is restricted to the stages that do (and those
that need only them), and the notes say so. ``LFD_BENCH_E2E_OVERRIDES="k=v k=v"`` appends
overrides (a smoke test of this file); they are named in the notes, and the figures are then not
the default run's.

    python -m benchmarks.run -k e2e
"""

from __future__ import annotations

import json
import os
import resource
import shlex
import subprocess
import sys
import tempfile
import time
from pathlib import Path

TARGET_GENERATED_S = 180.0
TARGET_CACHED_S = 90.0


def _available_stages() -> tuple[list[str], list[str]]:
    """(the pipeline's stages, the missing ones): every stage's function is imported with lfd.stages."""
    from lfd.stages import NAMES

    return list(NAMES), []


def _run(cwd: Path, args: list[str]) -> tuple[float, dict, str]:
    exe = str(Path(sys.executable).with_name("lfd"))
    t0 = time.perf_counter()
    p = subprocess.run([exe, *args], cwd=cwd, capture_output=True, text=True)
    wall = time.perf_counter() - t0
    if p.returncode:
        last = (p.stderr.strip().splitlines() or ["no output"])[-1]
        raise RuntimeError(f"lfd {' '.join(args)} failed (exit {p.returncode}): {last}")
    runs = sorted(cwd.glob("outputs/*/*/summary.json"), key=lambda f: f.stat().st_mtime)
    if not runs:
        raise RuntimeError(f"lfd {' '.join(args)}: no summary.json under {cwd}/outputs")
    return wall, json.loads(runs[-1].read_text()), p.stdout


def _stage_times(summary: dict) -> str:
    return ", ".join(
        f"{k} {v['seconds']:.1f}{' (cached)' if v.get('cached') else ''}" for k, v in summary.get("stages", {}).items()
    )


def bench_e2e() -> list[dict]:
    stages, missing = _available_stages()
    extra = shlex.split(os.environ.get("LFD_BENCH_E2E_OVERRIDES", ""))
    with tempfile.TemporaryDirectory(prefix="lfd-e2e-") as tmp:
        tmp = Path(tmp)
        args = [f"cache_dir={tmp / 'cache'}"]
        if missing:
            args.append(f"stages=[{','.join(stages)}]")
        args += extra
        t_gen, s_gen, _ = _run(tmp, args)
        t_cached, s_cached, _ = _run(tmp, args)
        peak_mb = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss / 1024
    if not s_cached.get("demos", {}).get("cached", False) and "demos" in s_cached.get("stages", {}):
        raise RuntimeError("the second run regenerated the demos: the cache was not used")
    what = "default config" + (
        f" restricted to stages {stages} ({', '.join(missing)} not available yet)" if missing else ""
    )
    if extra:
        what += f" + overrides {' '.join(extra)} (NOT the default run)"

    def rate(s):
        r = s.get("replay", {}).get("success_rate")
        return f"; replay success rate {r:.3f}" if isinstance(r, (int, float)) else ""

    common = f"`lfd` {what}, wall time of the process incl. start-up; peak RSS of the lfd process {peak_mb:.0f} MB"
    return [
        {
            "name": "end-to-end default run, demos generated (s)",
            "ours": t_gen,
            "peer": TARGET_GENERATED_S,
            "peer_name": "target",
            "unit": "s",
            "higher_is_better": False,
            "notes": f"fresh cache_dir; stages: {_stage_times(s_gen)}; {common}{rate(s_gen)}",
        },
        {
            "name": "end-to-end default run, demos cached (s)",
            "ours": t_cached,
            "peer": TARGET_CACHED_S,
            "peer_name": "target",
            "unit": "s",
            "higher_is_better": False,
            "notes": "second run, new run dir, same cache_dir; stages: "
            f"{_stage_times(s_cached)}; {common}{rate(s_cached)}",
        },
    ]


if __name__ == "__main__":
    print(json.dumps(bench_e2e(), indent=1))
