"""The Python API: light to import, the command's configs and errors, plugins selectable after
discover, building blocks on plain arrays."""

import subprocess
import sys
import textwrap

import numpy as np
import pytest

import lfd
from lfd import api
from lfd.errors import ConfigError, InputError


def test_import_lfd_stays_light_and_names_the_api():
    r = subprocess.run(
        [
            sys.executable,
            "-c",
            "import sys, lfd; print(sorted(m for m in ('lfd.api', 'hydra', 'torch', "
            "'mujoco') if m in sys.modules)); print(callable(lfd.compose))",
        ],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert r.returncode == 0, r.stderr
    assert r.stdout.split("\n")[:2] == ["[]", "True"]
    assert set(lfd._API) == set(api.__all__)
    with pytest.raises(AttributeError, match="no attribute 'nope'"):
        lfd.nope  # noqa: B018


def test_compose_is_the_commands_config_and_error():
    cfg = lfd.compose(["+experiment=smoke", "regressor=promp"])
    assert cfg.regressor.name == "promp" and cfg.demos.n_trials == 2
    with pytest.raises(ConfigError, match=r"^config error: controller.stifness=3: unknown key"):
        lfd.compose(["controller.stifness=3"])


def test_plugins_are_selectable_from_python_after_discover(tmp_path):
    (tmp_path / "half.py").write_text(
        textwrap.dedent("""
        from pydantic import Field
        from lfd.mocap.filters import FilterParams, KabschFilter
        from lfd.registry import register

        class HalfParams(FilterParams):
            factor: float = Field(0.5, gt=0)

        @register("filter", "half", HalfParams)
        class Half(KabschFilter):
            pass
        """)
    )
    lfd.discover([tmp_path])
    assert "half" in lfd.options("filter")
    f = lfd.build("filter", "half", factor=0.25)
    assert type(f).__name__ == "Half" and f.params.factor == 0.25
    assert lfd.compose(["filter=half", f"plugin_dirs=[{tmp_path}]"]).filter.factor == 0.5
    with pytest.raises(ConfigError, match="factor"):
        lfd.build("filter", "half", factor=-1)


def test_fit_gmr_on_plain_arrays_recovers_a_curve():
    rng = np.random.default_rng(0)
    t = np.tile(np.linspace(0, 1, 200), 3)
    y = np.stack([np.sin(2 * np.pi * t), t**2], 1) + rng.normal(0, 0.01, (len(t), 2))
    mean, cov = lfd.fit_gmr(t, y, n_components=8).predict(np.linspace(0.05, 0.95, 50))
    tq = np.linspace(0.05, 0.95, 50)
    assert mean.shape == (50, 2) and cov.shape == (50, 2, 2)
    assert np.abs(mean - np.stack([np.sin(2 * np.pi * tq), tq**2], 1)).max() < 0.05


def test_plain_array_entry_points_name_bad_shapes():
    with pytest.raises(InputError, match=r"reference: p has shape \(4, 2\); expected \(4, 3\)"):
        lfd.reference(np.arange(4.0), np.zeros((4, 2)), np.tile(np.eye(3), (4, 1, 1)))
    ref = lfd.reference(np.arange(4.0), np.zeros((4, 3)), np.tile(np.eye(3), (4, 1, 1)))
    with pytest.raises(InputError, match=r"bases: shape \(2,\); expected \(3,\) or \(N, 3\)"):
        lfd.place(ref, [0.1, 0.2])
    with pytest.raises(InputError, match=r"replay_trial: t \(4,\), q \(4, 6\).*\(T, 7\).*the gen3 has 7 joints"):
        lfd.replay_trial(np.arange(4.0), np.zeros((4, 6)), np.zeros(4), [0, 0, 0])
    with pytest.raises(InputError, match="not an lfd run directory"):
        lfd.load_run("/nonexistent/run")


def test_replay_trial_takes_any_arms_joints():
    """A 6-joint arm's trajectory replays through the API (the shape is the robot's, not the Gen3's): the UR5e
    holds its home posture for half a second within a milliradian."""
    from lfd.kinematics.robot import load_robot

    ur5e = load_robot({"name": "ur5e"})
    t = np.linspace(0.0, 0.5, 6)
    res = lfd.replay_trial(t, np.tile(ur5e.home, (6, 1)), np.full(6, 0.06), [0.5, 0.0, 0.0], robot={"name": "ur5e"})
    assert res.q.shape[1] == 6 and np.abs(res.q - ur5e.home).max() < 2e-3
    with pytest.raises(InputError, match=r"expected \(T,\), \(T, 6\).*the ur5e has 6 joints"):
        lfd.replay_trial(t, np.zeros((6, 7)), np.zeros(6), [0.5, 0, 0], robot={"name": "ur5e"})
