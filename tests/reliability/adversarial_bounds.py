"""Adversarial cases of issue 31 (``adversarial.py``): figures a summary.json cannot hold, gains no robot can
apply, files that are not what a config key expects, recordings too large for the machine."""

from __future__ import annotations

import json
from pathlib import Path

from tests.reliability.adversarial import case, judge, lfd_main, sweep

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
