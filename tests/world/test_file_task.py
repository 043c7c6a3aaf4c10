"""Task ``file``: a lab's own parts from an MJCF (named bodies and the {R} site), refused in one line
when a name is missing, and replayed by the robot like a built-in task."""

from __future__ import annotations

import numpy as np
import pytest

from lfd import registry
from lfd.errors import ConfigError
from lfd.kinematics.robot import robot_config
from lfd.sim.pool import run_trials
from lfd.testing.replay import scripted_plan, scripted_task

# a 40 mm square peg and a block with a 41.6 mm hole, 20 mm deep, {R} 5 mm above the block's body frame
PARTS = """<mujoco model="lab_parts">
  <worldbody>
    <body name="block">
      <site name="ft" pos="0 0 0.005"/>
      <geom type="box" pos="0 0 0.0025" size="0.03 0.03 0.0025" mass="0.2"/>
      <geom type="box" pos="0.0254 0 0.015" size="0.0046 0.03 0.01" mass="0.05"/>
      <geom type="box" pos="-0.0254 0 0.015" size="0.0046 0.03 0.01" mass="0.05"/>
      <geom type="box" pos="0 0.0254 0.015" size="0.03 0.0046 0.01" mass="0.05"/>
      <geom type="box" pos="0 -0.0254 0.015" size="0.03 0.0046 0.01" mass="0.05"/>
    </body>
    <body name="peg"><geom type="box" pos="0 0 0.025" size="0.02 0.02 0.025" mass="0.12"/></body>
  </worldbody>
</mujoco>"""


def _task(path, **kw):
    registry.load_builtins()
    return registry.validate_section(
        "task",
        {
            "name": "file",
            "scene": str(path),
            "fixed_body": "block",
            "held_body": "peg",
            "site": "ft",
            "grasp_width": 0.04,
            "height": 0.05,
            "grasp_height": 0.038,
            "hole_depth": 0.02,
            "hole_half_width": 0.0208,
            "clearance": 0.0008,
            **kw,
        },
    )


def test_a_scene_without_a_named_body_or_site_is_refused_in_one_line(tmp_path):
    f = tmp_path / "parts.xml"
    f.write_text(PARTS)
    with pytest.raises(
        ConfigError,
        match=r"^config error: task: scene '.*parts.xml' has no body 'bolt' \(held_body\); "
        r"bodies: block, peg$",
    ):
        _task(f, held_body="bolt")
    with pytest.raises(ConfigError, match=r"body 'block' has no site 'R'"):
        _task(f, site="R")
    with pytest.raises(ConfigError, match=r"no such MJCF file"):
        _task(tmp_path / "missing.xml")


def test_the_robot_replays_a_task_from_a_file(tmp_path):
    f = tmp_path / "parts.xml"
    f.write_text(PARTS)
    task = _task(f)
    assert task.part_mass == pytest.approx(0.12)
    robot = robot_config()
    placement, _ = scripted_task(task, robot, time_scale=0.5, rate=50.0)
    plan = scripted_plan(placement, task, robot)
    (r,) = run_trials(plan, np.zeros((1, 3)), workers=1)
    assert r.success, r.checks
    assert abs(r.checks["z_mm"]) < 1.0  # the peg's bottom on the site's plane: {R} is the file's site
    # seated and released: the file's peg weighs on the sensor at {R}
    np.testing.assert_allclose(r.wrench[-1, :3], [0, 0, -0.12 * 9.81], atol=0.1)
