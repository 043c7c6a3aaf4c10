"""Adversarial cases of issue 31 (``adversarial.py``): figures a summary.json cannot hold, gains no robot can
apply, files that are not what a config key expects, recordings too large for the machine."""

from __future__ import annotations

import contextlib
import io
import json
from pathlib import Path

from tests.reliability.adversarial import case, judge, lfd_main, sweep

# -- 4: sizes bounded before allocation ------------------------------------------------------------------


@case(4)
def csv_whose_rows_cannot_fit(tmp: Path) -> str:
    """A header of 10 000 markers and a million lines: the reader's array would not fit; refused before it is
    allocated (the lines are empty: the file is 1 MB, the array it asks for 240 GB)."""
    f = tmp / "wide.csv"
    f.write_text("time," + ",".join(f"m{k}_{a}" for k in range(10_000) for a in "xyz") + "\n" * 1_000_000)
    from lfd.mocap.readers.csv_export import read_csv

    return judge(lambda: read_csv(f), timeout=60)


@case(4)
def two_hour_long_csvs_at_a_1khz_reference(tmp: Path) -> str:
    """Two recordings of 3600 s and regressor.rate_hz=1000: the memory pre-flight takes their duration from
    the files (first and last rows), not a typical 60 s, and refuses before any stage runs."""
    for k in range(2):
        (tmp / f"take{k}.csv").write_text("time,a_x,a_y,a_z\n0,0,0,0\n1800,0,0,0\n3600,0,0,0\n")
    import lfd
    from lfd import limits

    cfg = lfd.compose(["+experiment=smoke", "demos=csv", f"demos.path={tmp}/*.csv", "regressor.rate_hz=1000"])
    # refused, or (a machine with over 92 GB free) an estimate for 3.6e6 reference samples, not 6e4
    return judge(lambda: limits.preflight(cfg), right=lambda est: est["regressor"] > 5e10)


# -- 6: silent wrong results refused ---------------------------------------------------------------------


def aggregate_replay(tmp: Path, **replay) -> str:
    """``lfd-aggregate`` on a one-job sweep whose summary.json holds these replay figures."""
    s = sweep(tmp)
    f = s / "0" / "summary.json"
    f.write_text(json.dumps({**json.loads(f.read_text()), "replay": replay}))
    from lfd.studies.aggregate import main

    # any table from these figures is a wrong one
    return judge(lambda: main([str(s), "--metrics", "replay.success_rate"]), victims=[f], right=lambda _: False)


@case(6)
def aggregate_negative_trial_count(tmp: Path) -> str:
    return aggregate_replay(tmp, success_rate=0.5, n_trials=-4)


@case(6)
def aggregate_absurd_trial_count(tmp: Path) -> str:
    return aggregate_replay(tmp, success_rate=0.5, n_trials=10**15)


@case(6)
def aggregate_success_rate_of_3(tmp: Path) -> str:
    return aggregate_replay(tmp, success_rate=3.0, n_trials=10)


# -- 7: no tracebacks ------------------------------------------------------------------------------------


@case(7)
def robot_urdf_names_a_c3d_file(tmp: Path) -> str:
    f = tmp / "trial.c3d"
    f.write_bytes(b"\x02\x50" + bytes(range(256)) * 4)  # a C3D's first bytes, then bytes that are no UTF-8
    run = tmp / "run"
    return judge(
        lfd_main(["+experiment=smoke", "progress=false", f"robot.urdf={f}", f"run_dir={run}"], tmp),
        right=lambda _: False,  # no run from a binary "URDF" is right
    )


RENDER_INTO_A_FULL_DISK = """
import resource, signal, sys
from pathlib import Path
import mujoco, numpy as np
from lfd.rundir import os_error_line
from lfd.viz.render import RenderError, render_job

job, out = Path(sys.argv[1]), Path(sys.argv[2])
job.mkdir()
m = mujoco.MjModel.from_xml_string('<mujoco><worldbody><geom size=".1"/></worldbody></mujoco>')
mujoco.mj_saveModel(m, str(job / "model.mjb"), None)
np.savez(job / "job.npz", qpos=np.zeros((1, 0)), captions=np.array(["x"]), width=64, height=64, shadows=False,
         lookat=np.zeros(3), distance=1.0, azimuth=0.0, elevation=-30.0)
# a disk that takes 64 bytes: writing more fails (EFBIG) in the render child, which inherits the limit
signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
resource.setrlimit(resource.RLIMIT_FSIZE, (64, 64))
try:
    render_job(job, out, 1, timeout=60)
except OSError as e:
    print(os_error_line(e)); sys.exit(2)
except RenderError as e:
    print(e); sys.exit(1)
"""


@case(7)
def render_onto_a_full_disk_blames_the_disk(tmp: Path) -> str:
    """The offscreen renderer's child cannot write its frames: the error names the file and the disk, not
    "install EGL" (a machine without any offscreen GL cannot tell the two apart: handled, said so)."""
    import subprocess
    import sys

    from lfd.errors import InputError

    out = tmp / "frames"

    def call():
        p = subprocess.run(
            [sys.executable, "-c", RENDER_INTO_A_FULL_DISK, str(tmp / "job"), str(out)],
            capture_output=True,
            text=True,
            timeout=170,
        )
        line = p.stdout.strip()
        if p.returncode == 2 and str(out) in line and "too large" in line:
            raise InputError(line)
        if p.returncode == 1 and "Errno 27" not in line:
            return "no offscreen GL on this machine"
        return line or p.stderr[-300:]

    return judge(call, right=lambda r: r == "no offscreen GL on this machine")


def compose_refused(overrides: list[str]) -> str:
    import lfd

    return judge(lambda: lfd.compose(overrides), right=lambda _: False)  # a config holding these is wrong


@case(6)
def controller_gains_no_robot_applies(tmp: Path) -> str:
    return compose_refused(["+experiment=smoke", "controller.stiffness=1e308", "controller.damping=1e300"])


@case(6)
def robot_nominal_stiffness_no_robot_applies(tmp: Path) -> str:
    return compose_refused(["+experiment=smoke", "robot=panda", "robot.stiffness=1e9"])


@case(6)
def null_space_gain_no_robot_applies(tmp: Path) -> str:
    return compose_refused(["+experiment=smoke", "controller=cartesian_impedance", "controller.null_damping=1e12"])


@case(6)
def tool_point_stiffness_no_robot_applies(tmp: Path) -> str:
    return compose_refused(["+experiment=smoke", "controller=cartesian_impedance", "controller.pos_stiffness=1e308"])


@case(6)
def variable_impedance_apparent_mass_no_robot_damps(tmp: Path) -> str:
    # the damping D = 2 zeta sqrt(K_max m) the apparent mass brings, not a gain the user wrote
    return compose_refused(["+experiment=smoke", "controller=variable_impedance", "controller.apparent_mass=1e12"])


@case(7)
def multirun_job_that_fails_leaves_its_siblings_complete(tmp: Path) -> str:
    """``lfd -m`` of two jobs whose first fails at run time (its recordings are missing): the other still
    runs and finishes with its summary, and the command ends naming job 0 and its folder."""
    import numpy as np

    from lfd.errors import InputError
    from lfd.mocap import writers
    from lfd.testing.mocap import make_recording
    from lfd.world.markers import MarkersConfig

    rec = make_recording(MarkersConfig(), np.random.default_rng(0), duration=2.0, rate=50.0)
    good = writers.write_wide_csv(rec, tmp / "take.csv", truth=False)
    sweep = tmp / "sweep"
    paths = ",".join(str(p) for p in (tmp / "missing.csv", good))
    argv = ["-m", "demos=csv", f"demos.path={paths}", "stages=[demos]", "progress=false", f"hydra.sweep.dir={sweep}"]
    main = lfd_main([*argv, f"cache_dir={tmp / 'cache'}"], tmp)

    def call():
        err = io.StringIO()
        try:
            with contextlib.redirect_stderr(err):
                main()
        except SystemExit as e:
            last = [ln for ln in err.getvalue().splitlines() if ln.strip()][-1:]
            done = [(sweep / str(j) / "summary.json").is_file() for j in range(2)]
            if e.code and done == [False, True] and last and f"job 0 ({sweep / '0'})" in last[0]:
                raise InputError(last[0]) from None
            return f"exit {e.code}, summaries {done}: {last}"
        return "exit 0"

    return judge(call, right=lambda _: False)


# -- 5: plugins cannot hang a run ------------------------------------------------------------------------

ENDLESS_PLUGIN = """
import sys, textwrap
from pathlib import Path
from lfd import registry
from lfd.errors import LfdError

f = Path(sys.argv[1])
f.write_text(textwrap.dedent('''
    from lfd.mocap.filters import FilterParams, KabschFilter
    from lfd.registry import register

    @register("filter", "spin", FilterParams)
    class Spin(KabschFilter):
        def process(self, rec, markers):
            while True:
                pass
'''))
registry.load_builtins()
registry._load_file(f)
try:
    registry.build("filter", {"name": "spin"}).process(None, None)
except LfdError as e:
    print(e)
    sys.exit(2)
"""


@case(5)
def plugin_process_that_never_returns(tmp: Path) -> str:
    """A plugin filter's ``process`` loops for ever: in the stage's process (its main thread) the per-call
    limit (``LFD_PLUGIN_TIMEOUT_S``, here 1 s) ends it in one line naming the plugin and the method."""
    import os
    import subprocess
    import sys

    from lfd.errors import InputError

    def call():
        env = {**os.environ, "LFD_PLUGIN_TIMEOUT_S": "1"}
        args = [sys.executable, "-c", ENDLESS_PLUGIN, str(tmp / "spin.py")]
        try:
            p = subprocess.run(args, capture_output=True, text=True, timeout=60, env=env)
        except subprocess.TimeoutExpired:
            return "still running after 60 s"
        line = p.stdout.strip()
        if p.returncode == 2 and "'spin': process ran past 1 s" in line:
            raise InputError(line)
        return line or p.stderr[-300:]

    return judge(call, right=lambda _: False)


QUITTING_PLUGIN = """
import os
from lfd.registry import register
from lfd.stats.regressors import GMRParams, GMRRegressor

@register("regressor", "quitter", GMRParams)
class Quitter(GMRRegressor):
    def fit(self, demos, seed=0):
        os._exit(0)
"""


@case(5)
def plugin_calls_os_exit_0_in_its_stage(tmp: Path) -> str:
    """A plugin regressor's ``fit`` calls ``os._exit(0)``: without ``lfd.exit_guard`` the command ends at once
    with exit code 0 and the stage unfinished, nothing said (a silent wrong result)."""
    import subprocess
    import sys

    from lfd.errors import InputError

    (tmp / "plugins").mkdir()
    (tmp / "plugins" / "quitter.py").write_text(QUITTING_PLUGIN)
    lfd = str(Path(sys.executable).with_name("lfd"))
    small = ["demos.n_trials=2", "demos.duration=10", "demos.render=false", "demos.plot=false"]
    figures = ["filter.figures=false", "regressor.figures=false", "progress=false"]
    args = [lfd, *small, *figures, "stages=[demos,filter,regressor]", "regressor=quitter", f"run_dir={tmp / 'run'}"]

    def call():
        p = subprocess.run(args + [f"cache_dir={tmp / 'cache'}"], cwd=tmp, capture_output=True, text=True, timeout=240)
        lines = [ln for ln in p.stderr.splitlines() if ln.strip()]
        stored = {s: bool(list((tmp / "run" / "artefacts" / s).glob("*/stage.json"))) for s in ("filter", "regressor")}
        said = len(lines) == 1 and "os._exit(0) was called inside the stage" in lines[0]
        if p.returncode != 0 and said and stored == {"filter": True, "regressor": False}:
            raise InputError(lines[0])  # the unfinished stage is not stored, the finished ones are kept
        return f"exit {p.returncode}: {p.stderr[-300:]}"

    return judge(call, right=lambda _: False)
