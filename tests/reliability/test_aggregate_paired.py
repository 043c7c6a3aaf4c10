"""Paired comparison of two arms: the exact McNemar test, and ``lfd-aggregate --paired`` on a multirun
whose jobs ran the same trials."""

from __future__ import annotations

import json
import math
import subprocess
from pathlib import Path

import numpy as np
import pytest

from lfd.analysis.proportions import mcnemar_exact, paired_outcomes, wilson_interval
from tests.reliability.conftest import LFD


def test_mcnemar_is_the_binomial_test_of_the_discordant_pairs():
    # by hand: b=1, c=6: 2 * (C(7,0) + C(7,1)) / 2^7 = 16/128
    assert mcnemar_exact(1, 6) == pytest.approx(16 / 128, abs=1e-15)
    assert mcnemar_exact(6, 1) == mcnemar_exact(1, 6)
    # b=0, c=5: 2 / 2^5; b=2, c=10: 2 * (1 + 12 + 66) / 4096
    assert mcnemar_exact(0, 5) == pytest.approx(2 / 32, abs=1e-15)
    assert mcnemar_exact(2, 10) == pytest.approx(2 * (1 + 12 + 66) / 4096, abs=1e-15)
    # balanced or no discordant pairs: no evidence, p = 1 (capped)
    assert mcnemar_exact(3, 3) == 1.0 and mcnemar_exact(0, 0) == 1.0
    with pytest.raises(ValueError):
        mcnemar_exact(-1, 2)


def test_paired_outcomes_count_the_table():
    a = np.array([1, 1, 1, 0, 0, 1, 1, 0], bool)
    b = np.array([1, 0, 0, 0, 1, 0, 1, 0], bool)
    p = paired_outcomes(a, b)
    assert (p["both"], p["a_only"], p["b_only"], p["neither"]) == (2, 3, 1, 2)
    assert p["a"]["successes"] == 5 and p["b"]["successes"] == 3 and p["n"] == 8
    assert p["a"]["ci95"] == list(wilson_interval(5, 8))
    assert p["mcnemar_p"] == pytest.approx(2 * (1 + 4) / 16)
    assert p["rate_difference"] == pytest.approx(2 / 8)
    with pytest.raises(ValueError):
        paired_outcomes(a, b[:-1])


def _job(sweep: Path, n: int, overrides: list[str], success: list[bool], disp: list[float], seat: list[float]):
    job = sweep / str(n)
    (job / ".hydra").mkdir(parents=True)
    (job / ".hydra" / "overrides.yaml").write_text("".join(f"- {o}\n" for o in overrides))
    trials = [
        {
            "displacement": {"dx_mm": d, "dy_mm": -d, "dyaw_deg": 0.5 * d},
            "success": s,
            "final": {"xy_mm": [e, 0.0]},
            "release": {"seat_mm": e},
        }
        for s, d, e in zip(success, disp, seat)
    ]
    summary = {
        "stages": {"replay": {"seconds": 1.0}},
        "replay": {"n_trials": len(trials), "success_rate": sum(success) / len(trials), "trials": trials},
    }
    (job / "summary.json").write_text(json.dumps(summary))


def test_aggregate_pairs_the_arms_trial_by_trial(tmp_path):
    sweep = tmp_path / "multirun" / "d" / "t"
    disp = [0.5, -1.0, 2.0, 0.1]
    # robot 0: joint_offsets seats trials 0-2, none only trial 0; robot 1: both seat 0 and 3, none also 1
    _job(sweep, 0, ["calibration=joint_offsets", "robot_error.seed=0"], [True, True, True, False], disp, [0.2] * 4)
    _job(sweep, 1, ["calibration=none", "robot_error.seed=0"], [True, False, False, False], disp, [1.2] * 4)
    _job(sweep, 2, ["calibration=joint_offsets", "robot_error.seed=1"], [True, False, False, True], disp, [0.4] * 4)
    _job(sweep, 3, ["calibration=none", "robot_error.seed=1"], [True, True, False, True], disp, [0.9] * 4)
    # robot 2's arms ran different displacements: not a pair, left out and counted
    _job(sweep, 4, ["calibration=joint_offsets", "robot_error.seed=2"], [True] * 4, disp, [0.1] * 4)
    _job(sweep, 5, ["calibration=none", "robot_error.seed=2"], [False] * 4, [d + 1 for d in disp], [3.0] * 4)
    r = subprocess.run(
        [LFD + "-aggregate", str(sweep), "--paired", "calibration"], capture_output=True, text=True, timeout=120
    )
    assert r.returncode == 0, r.stderr
    (rec,) = json.loads((sweep / "aggregate_paired.json").read_text())
    assert (rec["a_value"], rec["b_value"]) == ("joint_offsets", "none")
    assert rec["job_pairs"] == 2 and rec["unpaired_jobs"] == 1 and rec["n"] == 8
    assert (rec["a_only"], rec["b_only"], rec["both"], rec["neither"]) == (2, 1, 3, 2)
    assert rec["mcnemar_p"] == pytest.approx(mcnemar_exact(2, 1)) and rec["mcnemar_p"] == 1.0
    assert rec["a"]["successes"] == 5 and rec["b"]["successes"] == 4
    # seat error difference per robot: 0.2 - 1.2 = -1.0 and 0.4 - 0.9 = -0.5; t interval over 2 robots
    sd = rec["seat_mm_difference"]
    assert sd["n"] == 2 and sd["mean"] == pytest.approx(-0.75)
    half = 12.706204736174698 * np.std([-1.0, -0.5], ddof=1) / math.sqrt(2)
    assert sd["ci95"] == pytest.approx([-0.75 - half, -0.75 + half])
    md = (sweep / "aggregate_paired.md").read_text()
    assert "calibration=joint\\_offsets" in md and "McNemar" in md


def test_aggregate_refuses_to_pair_an_unswept_key(tmp_path):
    sweep = tmp_path / "m"
    _job(sweep, 0, ["calibration=none", "robot_error.seed=0"], [True], [0.0], [1.0])
    _job(sweep, 1, ["calibration=none", "robot_error.seed=1"], [False], [0.0], [1.0])
    r = subprocess.run(
        [LFD + "-aggregate", str(sweep), "--paired", "calibration"], capture_output=True, text=True, timeout=120
    )
    assert r.returncode == 2 and r.stderr.strip().count("\n") == 0
    assert "--paired calibration: not a swept override" in r.stderr and "robot_error.seed" in r.stderr
