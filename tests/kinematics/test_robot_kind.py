"""The robot kind: the Gen3's numbers and names live only in its module, configs select a robot, bad URDFs
are refused in one line naming the link or joint."""

import ast
from pathlib import Path

import numpy as np
import pytest

from lfd.errors import ConfigError, InputError
from lfd.kinematics.robot import load_robot

ROOT = Path(__file__).resolve().parents[2] / "lfd"
GEN3_HOME = ROOT / "kinematics" / "robots" / "gen3.py"
# distinctive numbers of Kinova's published description (origins, limits, masses) and its names
GEN3_NUMBERS = {
    0.15643,
    0.005375,
    0.12838,
    0.21038,
    0.006375,
    0.20843,
    0.00017505,
    0.10593,
    0.061525,
    1.3963,
    1.2218,
    2.24,
    2.57,
    2.09,
    1.697,
    1.3773,
    1.1636,
    0.9302,
    0.6781,
}
GEN3_STRINGS = (
    "joint_1",
    "joint_7",
    "end_effector_link",
    "bracelet_link",
    "half_arm_",
    "spherical_wrist_",
    "gen3.urdf",
)
GEN3_IDENTIFIERS = ("gen3", "kinova", "kortex")


def _docstrings(tree) -> set[int]:
    out = set()
    for node in ast.walk(tree):
        if isinstance(node, (ast.Module, ast.ClassDef, ast.FunctionDef, ast.AsyncFunctionDef)):
            body = node.body
            if body and isinstance(body[0], ast.Expr) and isinstance(body[0].value, ast.Constant):
                out.add(id(body[0].value))
    return out


def gen3_constants(path: Path) -> list[str]:
    """Every Gen3 number, name or identifier in the code of ``path`` (comments and docstrings are prose)."""
    tree = ast.parse(path.read_text(), str(path))
    docs = _docstrings(tree)
    hits = []
    for node in ast.walk(tree):
        where = f"{path.relative_to(ROOT.parent)}:{getattr(node, 'lineno', '?')}"
        if isinstance(node, ast.Constant) and id(node) not in docs:
            v = node.value
            if isinstance(v, float) and v in GEN3_NUMBERS:
                hits.append(f"{where}: {v}")
            elif isinstance(v, str) and (s := next((g for g in GEN3_STRINGS if g in v), None)):
                hits.append(f"{where}: {s!r}")
        names = (
            [node.id]
            if isinstance(node, ast.Name)
            else [node.attr]
            if isinstance(node, ast.Attribute)
            else [node.name]
            if isinstance(node, (ast.FunctionDef, ast.ClassDef))
            else []
        )
        hits += [f"{where}: {n}" for n in names if any(g in n.lower() for g in GEN3_IDENTIFIERS)]
    return hits


def test_no_gen3_constant_outside_its_module():
    files = [f for f in sorted(ROOT.rglob("*.py")) if f != GEN3_HOME]
    hits = [h for f in files for h in gen3_constants(f)]
    assert not hits, "Gen3 constants outside lfd/kinematics/robots/gen3.py:\n" + "\n".join(hits)
    assert gen3_constants(GEN3_HOME), "the scan finds nothing even in the Gen3's own module"


def test_default_robot_is_the_gen3_from_its_config():
    from lfd.composition import compose_checked

    cfg = compose_checked([])
    assert cfg.robot.name == "gen3" and cfg.robot.tool_link == "end_effector_link"
    m = load_robot(cfg.robot)
    assert m.n == 7 and m.joint_names == [f"joint_{i}" for i in range(1, 8)]
    np.testing.assert_allclose(m.tau_max, [39] * 4 + [9] * 3)
    np.testing.assert_allclose(m.stiffness, [300] * 4 + [100] * 3)
    # overridable limits and per-joint values, checked against the arm's joint count
    m2 = load_robot({"tau_max": [20.0], "q_upper": [1.0] * 7, "q_lower": [-1.0] * 7, "home": [0.0] * 7})
    np.testing.assert_allclose(m2.tau_max, 20.0)
    np.testing.assert_allclose(m2.q_upper, 1.0)
    with pytest.raises(ConfigError, match=r"robot.tau_max=.*2 values; expected 7"):
        load_robot({"tau_max": [20.0, 3.0]})
    with pytest.raises(ConfigError, match="robot: unknown implementation 'nope'"):
        load_robot({"name": "nope"})


def _gen3_text():
    from lfd.kinematics.robots.gen3 import ASSET

    return ASSET.read_text()


def _write(tmp_path, text, name="arm.urdf"):
    p = tmp_path / name
    p.write_text(text)
    return str(p)


def test_any_urdf_with_robot_urdf(tmp_path):
    """``robot=urdf robot.urdf=PATH robot.base_link=... robot.tool_link=...`` from the command line."""
    from lfd.composition import compose_checked

    path = _write(tmp_path, _gen3_text())
    cfg = compose_checked(
        ["robot=urdf", f"robot.urdf={path}", "robot.base_link=base_link", "robot.tool_link=end_effector_link"]
    )
    m, ref = load_robot(cfg.robot), load_robot()
    q = ref.home + np.random.default_rng(0).uniform(-0.5, 0.5, (3, 7))
    np.testing.assert_allclose(m.fk(q).numpy(), ref.fk(q).numpy(), atol=1e-15)
    np.testing.assert_allclose(m.home, (m.q_lower + m.q_upper) / 2 * ~m.continuous)  # no home given: mid-range
    with pytest.raises(ConfigError, match="robot.tool_link=''"):
        load_robot(compose_checked(["robot=urdf", f"robot.urdf={path}"]).robot)
    with pytest.raises(ConfigError, match="robot.urdf=''"):
        load_robot({"name": "urdf", "tool_link": "end_effector_link"})


def test_a_joint_axis_other_than_z_is_folded_into_the_transforms(tmp_path):
    text = _gen3_text()
    i = text.index('<joint name="joint_3"')
    j = text.index('<axis xyz="0 0 1"/>', i)
    path = _write(tmp_path, text[:j] + '<axis xyz="0 0 -1"/>' + text[j + len('<axis xyz="0 0 1"/>') :])
    m, ref = load_robot({"name": "urdf", "urdf": path, "tool_link": "end_effector_link"}), load_robot()
    q = ref.home + np.random.default_rng(1).uniform(-0.5, 0.5, (4, 7))
    q_flip = q * np.array([1, 1, -1, 1, 1, 1, 1])
    np.testing.assert_allclose(m.fk(q_flip).numpy(), ref.fk(q).numpy(), atol=1e-12)
    # the fused kernel (the solver's hot path) reads the folded transforms
    import torch

    R_E, p_E, z, o = m.kernel.fk(torch.as_tensor(q_flip))
    T_ref = ref.fk(q).numpy()
    np.testing.assert_allclose(R_E.numpy(), T_ref[:, :3, :3], atol=1e-12)
    np.testing.assert_allclose(p_E.numpy(), T_ref[:, :3, 3], atol=1e-12)
    J = m.kernel.jacobian(z, o, p_E).numpy()
    np.testing.assert_allclose(J * np.array([1, 1, -1, 1, 1, 1, 1]), ref.jacobian(q).numpy(), atol=1e-12)
    np.testing.assert_allclose(m.jacobian(q_flip).numpy(), J, atol=1e-12)


@pytest.mark.parametrize(
    "edit, cfg, message",
    [
        # the tool link does not hang below the base link
        (
            None,
            {"base_link": "forearm_link", "tool_link": "shoulder_link"},
            "'shoulder_link' does not hang below base link 'forearm_link'",
        ),
        (
            lambda t: t.replace('lower="-2.24" upper="2.24"', ""),
            {},
            "joint joint_2 .revolute. has no <limit lower= upper=>",
        ),
        (
            lambda t: t.replace('effort="9.0" velocity="1.2218"', 'velocity="1.2218"', 1),
            {},
            "joint joint_5 has no velocity/effort",
        ),
        (
            lambda t: (
                t[: t.index("<inertial>", t.index('<link name="forearm_link"'))]
                + t[t.index("</inertial>", t.index('<link name="forearm_link"')) + len("</inertial>") :]
            ),
            {},
            "link forearm_link .below joint joint_4. has no inertial mass",
        ),
        (
            lambda t: t.replace('<joint name="joint_4" type="revolute">', '<joint name="joint_4" type="prismatic">'),
            {},
            "joint joint_4 is prismatic",
        ),
        (None, {"tool_link": "forearm_link"}, "4 movable joints from base_link to forearm_link; expected at least 6"),
        (None, {"tool_link": "nope_link"}, "tool link 'nope_link' not found"),
    ],
)
def test_bad_urdfs_are_refused_in_one_line_naming_the_link_or_joint(tmp_path, edit, cfg, message):
    text = _gen3_text()
    path = _write(tmp_path, edit(text) if edit else text)
    with pytest.raises(InputError, match=message) as e:
        load_robot({"name": "urdf", "urdf": path, "tool_link": "end_effector_link", **cfg})
    assert "\n" not in str(e.value) and path in str(e.value)


def test_a_robot_section_crosses_to_worker_processes():
    """The replay's worker processes receive the plan's robot section by pickle."""
    import pickle

    from lfd.kinematics.robot import robot_config

    cfg = robot_config({"name": "panda", "tau_max": [50.0]})
    back = pickle.loads(pickle.dumps(cfg))
    assert back == cfg and back.name == "panda" and load_robot(back).tau_max.tolist() == [50.0] * 7


def test_the_command_line_refuses_a_bad_urdf_before_anything_runs(tmp_path):
    from lfd import app

    path = _write(tmp_path, "<robot name='x'><link name='a'/></robot>")
    with pytest.raises(InputError, match="tool link 'flange' not found; expected one of \\['a'\\]"):
        app.preflight(["robot=urdf", f"robot.urdf={path}", "robot.tool_link=flange"])
