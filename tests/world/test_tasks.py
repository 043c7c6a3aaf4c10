"""The task kind: box_in_box (the default) and peg_in_hole registered, their scenes, success tests,
and no box-specific name or number outside the box_in_box module."""

from __future__ import annotations

import pickle
import re
from pathlib import Path

import mujoco
import numpy as np
import pytest

from lfd import registry
from lfd.errors import ConfigError
from lfd.geometry import rot_x
from lfd.world import scene as S
from lfd.world.task import TaskBase
from lfd.world.tasks.box_in_box import BoxInBox
from lfd.world.tasks.peg_in_hole import PegInHole
from tests.helpers import composed

LFD = Path(__file__).resolve().parents[2] / "lfd"
# the modules that build, judge and demonstrate a task: they speak the generic vocabulary only
GENERIC = [
    "world/scene.py",
    "world/hand_held.py",
    "world/tasks/hole.py",
    "sim/success.py",
    "sim/held_start.py",
    *[f"{d}/{p.name}" for d in ("synth", "control", "placement", "stats", "analysis") for p in (LFD / d).glob("*.py")],
]


def test_no_box_specific_name_or_number_outside_the_box_in_box_module():
    own = (
        set(BoxInBox.model_fields)
        - set(TaskBase.model_fields)
        - {"clearance", "chamfer", "wall_thickness", "grasp_height"}
    )
    alternatives = "|".join(sorted(own | {"inner_half"}))
    names = re.compile(rf"\.({alternatives})\b")
    numbers = re.compile(
        r"\b0\.038\b|\b0\.052\b|np\.pi / 2\)"
    )  # the box's grasp height, hole width, 90-degree symmetry
    hits = [
        f"{rel}:{i}: {line.strip()}"
        for rel in GENERIC
        for i, line in enumerate((LFD / rel).read_text().splitlines(), 1)
        if names.search(line) or numbers.search(line)
    ]
    assert not hits, "box-specific names outside lfd/world/tasks/box_in_box.py:\n" + "\n".join(hits)
    assert names.search("task.box_size") and numbers.search("x = 0.038")  # the patterns do find them
    # and no module reads the box's own names off a task (every task answers the generic ones only)
    on_task = re.compile(rf"\btask\.({alternatives})\b", re.I)
    hits = [
        f"{p.relative_to(LFD)}:{i}: {line.strip()}"
        for p in sorted(LFD.rglob("*.py"))
        if p.relative_to(LFD).as_posix() != "world/tasks/box_in_box.py"
        for i, line in enumerate(p.read_text().splitlines(), 1)
        if on_task.search(line)
    ]
    assert not hits, "the box's names read off a task:\n" + "\n".join(hits)
    assert not hasattr(PegInHole(), "box_size")  # no aliases: a name a task does not define is an error
    # nor the box's names in config keys and contact labels that hold for any task (issue 29): only the
    # table of renamed keys names them (lfd/summary_keys.py, so that old ones are refused or upgraded)
    old = re.compile(
        r"\bbox_nominal\b|\bbox_mm\b|\bbox_yaw_deg\b|\bbox-(receptacle|table)\b|\b(pad|gripper)-box\b|gripper-receptacle"
        r"|\breceptacle_(mm|yaw_deg)\b|\bbox_obs_err|gripper_touched_receptacle|\bbox_(offset|spread)_(mm|deg)\b"
        r"|\b(nominal|grasp|seat)_box_start\b|\bsim[./]box_start\b"
        r"|does not use the box|\bbox \+ displacement|\bbox, not the displacement"
    )
    hits = [
        f"{p.relative_to(LFD.parent)}:{i}: {line.strip()}"
        for p in sorted([*LFD.rglob("*.py"), *(LFD.parent / "conf").rglob("*.yaml")])
        if p.relative_to(LFD.parent).as_posix() not in ("lfd/world/tasks/box_in_box.py", "lfd/summary_keys.py")
        for i, line in enumerate(p.read_text().splitlines(), 1)
        if old.search(line)
    ]
    assert not hits, "the box's names in generic config keys or contact labels:\n" + "\n".join(hits)
    found = (
        "replay.box_nominal=seat",
        "situations.box_mm: 5",
        "box_yaw_deg",
        '"box-receptacle"',
        "pad-box",
        "box-table",
    )
    found += (
        "replay.situations.receptacle_mm=50",
        "receptacle_yaw_deg",
        '"box_obs_err_mm"',
        "box_obs_err_mm_mean",
        "gripper_touched_receptacle_trials",
        '"box_offset_mm"',
        "box_spread_mm",
        "box_spread_deg",
        "from lfd.sim.box_start import nominal_box_start",
        "grasp_box_start(",
        "seat_box_start",
        '"box + displacement; does not use the box"',
        "box, not the displacement",
    )
    assert all(old.search(s) for s in (*found, "gripper-box", "gripper-receptacle"))  # the pattern finds them
    assert not old.search(
        "held_nominal held_mm pad-held held-fixed box_size box_geom fixed_mm fixed_yaw_deg box-in-box held_obs_err_mm "
        "gripper_touched_fixed held_offset_mm held_spread_deg task.box_start box_start_R nominal_held_start "
        "held part + displacement; does not use the held part"
    )


def test_tasks_are_a_registered_kind_selected_by_name():
    registry.load_builtins()
    assert {"box_in_box", "peg_in_hole"} <= set(registry.options("task"))
    assert composed("task", "box_in_box")["box_size"] == pytest.approx(0.05)
    peg = registry.validate_section("task", composed("task", "peg_in_hole"))
    assert isinstance(peg, PegInHole) and peg.success == "depth" and peg.part_width == pytest.approx(0.02)
    # the validated section goes to the replay's worker processes
    assert pickle.loads(pickle.dumps(peg)) == peg and type(pickle.loads(pickle.dumps(peg))) is type(peg)
    with pytest.raises(ConfigError, match=r"task.*success.*'nope'.*registered: depth, seated"):
        registry.validate_section("task", {"name": "peg_in_hole", "success": "nope"})


def test_peg_in_hole_scene_is_a_cylinder_in_a_chamfered_polygon_of_boxes():
    task = PegInHole()
    m = S.build_scene(task).compile()
    peg = m.geom("box_geom")
    assert peg.type[0] == mujoco.mjtGeom.mjGEOM_CYLINDER and peg.size[0] == pytest.approx(0.01)
    walls = [g for g in range(m.ngeom) if m.geom(g).name.startswith("rec_wall_")]
    chamfers = [g for g in range(m.ngeom) if m.geom(g).name.startswith("rec_chamfer_")]
    assert len(walls) == len(chamfers) == task.facets
    # every wall's inner face is 0.2 mm from the peg's side: the radial clearance at a facet's centre
    centre = m.body("receptacle").pos
    inner = [np.linalg.norm(m.geom_pos[g][:2]) - m.geom_size[g][0] for g in walls]
    assert np.allclose(inner, task.diameter / 2 + 0.0002) and np.allclose(centre[:2], task.p_W_R[:2])
    assert not m.opt.disableflags & mujoco.mjtDisableBit.mjDSBL_MULTICCD  # face contacts give several points
    # the peg stands on the table where the task starts it
    d = mujoco.MjData(m)
    for _ in range(400):
        mujoco.mj_step(m, d)
    p_B = d.site("B").xpos - centre
    assert np.allclose(p_B[:2], task.part_start[:2], atol=1e-4) and abs(p_B[2] - task.rest_z_R) < 1e-4
    assert d.site("B").xmat.reshape(3, 3)[2, 2] > np.cos(np.radians(0.1))


def test_each_task_judges_with_its_own_predicate_and_tolerances():
    box, peg = BoxInBox(), PegInHole()
    up, tilted = np.eye(3), rot_x(np.radians(2.5))
    at = lambda z_mm, x_mm=0.0: np.array([x_mm, 0.0, z_mm]) * 1e-3  # noqa: E731
    assert box.check_success(at(1.5), up, False)["success"] and not peg.check_success(at(1.5), up, False)["success"]
    assert (
        box.check_success(at(0.5), tilted, False)["success"]
        and not peg.check_success(at(0.5), tilted, False)["success"]
    )
    assert peg.check_success(at(0.5, 1.5), up, False)["success"]  # depth: the hole bounds x, y
    assert not peg.check_success(at(0.5), up, True)["success"]  # still held
    assert box.yaw_period == pytest.approx(np.pi / 2) and box.twist_ok and not peg.twist_ok


def test_a_twist_law_on_a_round_peg_is_refused_when_the_config_is_composed():
    from lfd import composition

    composition.discover(["plugins"])

    def validated(*overrides):
        from omegaconf import OmegaConf

        return composition.validate(OmegaConf.to_container(composition.compose(list(overrides)), resolve=True))

    with pytest.raises(
        ConfigError,
        match=r"^config error: adaptation: gain_twist=30: .*task peg_in_hole.*"
        r"set adaptation.gain_twist=0$",
    ):
        validated("task=peg_in_hole", "adaptation=wrench_servo")
    assert (
        validated("task=peg_in_hole", "adaptation=wrench_servo", "adaptation.gain_twist=0").adaptation.gain_twist == 0
    )
    assert validated("adaptation=wrench_servo").task.twist_ok  # the box: twisting back is what the law is for
