"""``lfd-aggregate --paired KEY --baseline VALUE``: every other value against the baseline only, with
the paired differences of the replay's insertion metrics; bad use refused in one line."""

import json
import math
import subprocess
from pathlib import Path

import numpy as np
import pytest

from lfd.analysis.proportions import mcnemar_exact
from tests.reliability.test_aggregate_paired import LFD


def _job(sweep: Path, n: int, overrides: list[str], success, peak, seat_s, wall=1.0):
    job = sweep / str(n)
    (job / ".hydra").mkdir(parents=True)
    (job / ".hydra" / "overrides.yaml").write_text("".join(f"- {o}\n" for o in overrides))
    trials = [
        {
            "displacement": {"dx_mm": float(i), "dy_mm": 0.0, "dyaw_deg": 0.0},
            "success": s,
            "final": {"xy_mm": [0.1, 0.0]},
            "peak_force_N": p,
            "interventions": 0,
            "time_to_seat_s": t,
            "wrench_rmse_dtw": {"force_norm_N": p / 10},
            "wall_s": wall,
            "realtime_factor": 2.0 / wall,
        }
        for i, (s, p, t) in enumerate(zip(success, peak, seat_s))
    ]
    summary = {
        "stages": {"replay": {"seconds": 1.0}},
        "replay": {
            "n_trials": len(trials),
            "success_rate": sum(success) / len(trials),
            "trials": trials,
            "insertion": {"peak_force_N": {"estimate": float(np.mean(peak))}},
        },
    }
    (job / "summary.json").write_text(json.dumps(summary))


def _sweep(tmp_path):
    sweep = tmp_path / "multirun" / "d" / "t"
    n = 0
    for seed in (0, 1):
        # none lands two trials of four on the rim; "push" seats three and presses less; "wait" seats the same two
        for policy, success, peak, seat in (
            ("none", [True, False, True, False], [10.0, 30.0, 10.0, 30.0], [0.1, None, 0.1, None]),
            ("push", [True, True, True, False], [8.0, 12.0, 9.0, 20.0 + seed], [0.3, 0.5, 0.2, None]),
            ("wait", [True, False, True, False], [10.0] * 4, [0.6, None, 0.6, None]),
        ):
            _job(
                sweep,
                n,
                [f"adaptation={policy}", f"robot_error.seed={seed}"],
                success,
                peak,
                seat,
                wall=1.0 if policy == "none" else 1.1 + 0.1 * seed,
            )
            n += 1
    return sweep


def test_each_policy_against_the_baseline_with_paired_differences(tmp_path):
    sweep = _sweep(tmp_path)
    r = subprocess.run(
        [LFD + "-aggregate", str(sweep), "--paired", "adaptation", "--baseline", "none"],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert r.returncode == 0, r.stderr
    recs = json.loads((sweep / "aggregate_paired.json").read_text())
    # against none only: push vs none and wait vs none, not push vs wait; A is the policy, B the baseline
    assert [(x["a_value"], x["b_value"]) for x in recs] == [("push", "none"), ("wait", "none")]
    push, wait = recs
    assert push["job_pairs"] == 2 and push["n"] == 8
    assert (push["a_only"], push["b_only"]) == (2, 0) and push["mcnemar_p"] == pytest.approx(mcnemar_exact(2, 0))
    # peak force A - B per robot: mean(-2, -18, -1, -10) = -7.75 and mean(-2, -18, -1, -9) = -7.5
    pf = push["peak_force_N_difference"]
    assert pf["n"] == 2 and pf["mean"] == pytest.approx(-7.625)
    half = 12.706204736174698 * np.std([-7.75, -7.5], ddof=1) / math.sqrt(2)
    assert pf["ci95"] == pytest.approx([-7.625 - half, -7.625 + half])
    # time to seat over the trials both arms seated (0 and 2): +0.2 and +0.1 -> +0.15 per robot
    assert push["time_to_seat_s_difference"]["mean"] == pytest.approx(0.15)
    assert push["wrench_rmse_dtw_force_N_difference"]["mean"] == pytest.approx(-0.7625)
    # what the policy costs: its trials' wall time over none's, per robot 1.1 and 1.2
    assert push["wall_s_ratio"]["mean"] == pytest.approx(1.15) and "wall_s_difference" not in push
    assert push["wall_per_sim_s_ratio"]["mean"] == pytest.approx(1.15)
    assert wait["a_only"] == wait["b_only"] == 0 and wait["mcnemar_p"] == 1.0
    assert wait["time_to_seat_s_difference"]["mean"] == pytest.approx(0.5)
    md = (sweep / "aggregate_paired.md").read_text()
    assert "peak force A - B, N" in md and "time to seat A - B, s" in md and "-7.625" in md
    assert "trial wall time A / B" in md and "| 1.150 \\[0.515, 1.785\\] (n=2) |" in md
    # no replay artefacts in these jobs: the figure is skipped with a line, the table stands
    assert push["wrench_figure"] is None and "no wrench figure for push vs none" in r.stderr
    pooled = (sweep / "aggregate_pooled.md").read_text()
    assert "peak contact force" in pooled


@pytest.mark.parametrize(
    "args, msg",
    [
        (["--paired", "adaptation", "--baseline", "nonee"], "--baseline nonee: not a value of adaptation"),
        (["--baseline", "none"], "--baseline needs --paired KEY"),
    ],
)
def test_a_bad_baseline_is_refused_in_one_line(tmp_path, args, msg):
    sweep = _sweep(tmp_path)
    r = subprocess.run([LFD + "-aggregate", str(sweep), *args], capture_output=True, text=True, timeout=120)
    assert r.returncode == 2 and msg in r.stderr and r.stderr.strip().count("\n") == 0, r.stderr
