"""The online adaptation stacked on replays in new situations: each trial's policy acts in that trial's {R}."""

import dataclasses
from types import SimpleNamespace

import numpy as np

from lfd.kinematics.robot import RobotModel
from lfd.sim.situation_frames import draw_situations, frames_for
from lfd.sim.situations import run_situations
from tests.control.test_adaptation import policies  # noqa: F401  (the test policies 'shift' and 'hold')
from tests.sim.test_situations_replay import ROBOT, exact_truth, make_cfg, make_plan, scripted  # noqa: F401


def test_a_correction_in_R_follows_a_moved_and_turned_receptacle(scripted, policies):  # noqa: F811
    """The receptacle moved 100 mm and turned 30 deg: the robot's base relative to {R} is the trial's own, and a
    3 mm correction along x of {R} moves the tool 3 mm along x of that {R} (a policy handed the nominal base
    would move it 1.5 mm along y of it as well)."""
    placement, ref = scripted
    cfg = make_cfg(n=1, fixed_mm=100, fixed_yaw_deg=30, observe=False)
    out = {}
    for name, adaptation in (("plain", None), ("shift", {"name": "shift", "dx_mm": 3.0})):
        plan = dataclasses.replace(make_plan(placement, cfg.replay), adaptation=adaptation)  # validated
        results, s = run_situations(
            cfg,
            plan,
            placement,
            SimpleNamespace(T_R_S=placement.T_R_S),
            dataclasses.replace(ref, regressor="oracle"),
            None,
            exact_truth(placement),
            np.zeros((1, 3)),
            np.random.default_rng(0),
        )
        assert s["n_feasible"] == 1 and abs(abs(s["trials"][0]["fixed_yaw_deg"]) - 30) < 1e-9
        out[name] = results[0]
    assert out["plain"].adaptation is None and out["shift"].adaptation["policy"] == "shift"
    # the trial's true base in {R}: the same draws run_situations made (situation, then frames)
    rng = np.random.default_rng(0)
    ts = frames_for(cfg, plan, placement.T_R_S, draw_situations(cfg.replay.situations, 1, rng)[0], np.zeros(3), rng)
    assert np.hypot(*(ts.T_R_S_true[:2, 3] - placement.T_R_S[:2, 3])) > 0.05  # the base did move relative to {R}
    model = RobotModel(ROBOT)
    k = np.searchsorted(out["plain"].t, placement.t[0] + 0.55 * (placement.t[-1] - placement.t[0]))
    tool = {n: (ts.T_R_S_true @ model.fk(r.q[k : k + 1]).numpy()[0])[:3, 3] for n, r in out.items()}
    np.testing.assert_allclose(tool["shift"] - tool["plain"], [0.003, 0.0, 0.0], atol=3e-4)
