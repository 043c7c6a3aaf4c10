"""The shared world: below synth and sim, one marker layout, the robot's errors as their own section."""

import ast
from pathlib import Path

import numpy as np
import pytest

import lfd
from lfd.calibration.methods import JointOffsetsParams
from lfd.composition import compose_checked
from lfd.errors import ConfigError
from lfd.pipeline import stage_hashes
from lfd.stages import SPECS
from lfd.world.markers import MarkersConfig, resolve_layout
from lfd.world.robot_error import RobotError, robot_truth

PKG = Path(lfd.__file__).parent
WORLD_MAY_IMPORT = (
    "lfd.types",
    "lfd.errors",
    "lfd.geometry",
    "lfd.plotting",
    "lfd.registry",
    "lfd.config",
    "lfd.artefacts",
    "lfd.world",
)


def _lfd_imports(folder: Path) -> dict[str, set[str]]:
    """file -> the lfd modules it imports (anywhere in the file, functions included)."""
    out = {}
    for f in sorted(folder.rglob("*.py")):
        mods = set()
        for node in ast.walk(ast.parse(f.read_text())):
            if isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
                mods |= {node.module} | {f"{node.module}.{a.name}" for a in node.names}
            elif isinstance(node, ast.Import):
                mods |= {a.name for a in node.names}
        out[str(f.relative_to(PKG))] = {m for m in mods if m == "lfd" or m.startswith("lfd.")}
    return out


def _under(mod: str, prefixes) -> bool:
    return any(mod == p or mod.startswith(p + ".") for p in prefixes)


def test_world_imports_only_the_layers_below_it():
    bad = {
        f: sorted(m for m in mods if not _under(m, WORLD_MAY_IMPORT)) for f, mods in _lfd_imports(PKG / "world").items()
    }
    assert not {f: m for f, m in bad.items() if m}


@pytest.mark.parametrize("pkg, other", [("synth", "lfd.sim"), ("sim", "lfd.synth")])
def test_synth_and_sim_do_not_import_each_other(pkg, other):
    back = {f: sorted(m for m in mods if _under(m, (other,))) for f, mods in _lfd_imports(PKG / pkg).items()}
    assert not {f: m for f, m in back.items() if m}


def test_one_gripper_layout_read_by_the_simulation_and_the_calibration():
    m = MarkersConfig()
    layout = resolve_layout(None)
    assert list(layout.gripper) == list(m.gripper) == ["G1", "G2", "G3", "G4"]
    np.testing.assert_array_equal(layout.gripper_points, m.gripper_points())
    assert JointOffsetsParams().tool_markers == m.gripper  # the robot's gripper carries the same markers
    moved = {**{k: list(v) for k, v in m.gripper.items()}, "G1": [0.031, 0.02, -0.1]}
    assert resolve_layout({"gripper": moved}).gripper["G1"][0] == 0.031


def test_layout_dict_errors_name_the_field():
    with pytest.raises(ConfigError, match=r"markers\.gripper.*>= 4 gripper markers"):
        resolve_layout({"gripper": {"G1": [0, 0, 0]}})


def test_robot_error_is_its_own_section():
    cfg = compose_checked(["robot_error.seed=3", "robot_error.joint_offset_sigma_deg=0.25"])
    assert cfg.robot_error == RobotError(seed=3, joint_offset_sigma_deg=0.25)
    dq, T = robot_truth(cfg.robot_error, np.eye(4))
    dq0, _ = robot_truth(RobotError(seed=3, joint_offset_sigma_deg=0.5), np.eye(4))
    np.testing.assert_allclose(dq, dq0 / 2, rtol=1e-12)  # same draw, half the sigma
    with pytest.raises(ConfigError, match=r"replay\.robot_error.*unknown key"):
        compose_checked(["replay.robot_error.seed=1"])  # moved out of replay: refused, naming the key


def test_calibration_hash_ignores_the_replay_section():
    base = stage_hashes(compose_checked(["+experiment=smoke"]), SPECS)
    trials = stage_hashes(compose_checked(["+experiment=smoke", "replay.n_trials=5"]), SPECS)
    assert trials["calibration"] == base["calibration"] and trials["placement"] == base["placement"]
    assert trials["replay"] != base["replay"]
    robot = stage_hashes(compose_checked(["+experiment=smoke", "robot_error.seed=8"]), SPECS)
    assert robot["calibration"] != base["calibration"] and robot["replay"] != base["replay"]
