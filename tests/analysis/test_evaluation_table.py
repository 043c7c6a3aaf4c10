"""The evaluation table's statistics from trial records (lfd.analysis.evaluation_table), without simulating."""

import csv
import io

import numpy as np
import pytest

from lfd.analysis import clustered as cl
from lfd.analysis import evaluation_files as ef
from lfd.analysis import evaluation_table as et
from lfd.types import Replay


def _trials(row, demo_seeds, robots=4, n=6, p=0.7, shift=0.0, seed=0):
    rng = np.random.default_rng(seed)
    out = []
    for d in demo_seeds:
        for r in range(robots):
            for i in range(n):
                out.append(
                    {
                        "row": row,
                        "split": "development",
                        "demo_seed": d,
                        "robot_seed": r,
                        "trial": i,
                        "success": bool(rng.random() < p),
                        "dtw_force_N": 3.0 + shift + rng.random(),
                        "dtw_torque_Nm": None if i == 0 else 0.1 + rng.random() / 10,
                        "peak_force_N": 20.0 + i,
                        "interventions": i % 2,
                        "penetration_mm": 0.01 * i,
                    }
                )
    return out


def test_rows_and_comparisons_are_the_statistics_of_their_paired_trials():
    trials = _trials("a", [0, 1], seed=1) + _trials("b", [0], p=0.4, shift=2.0, seed=2) + _trials("c", [0, 1], seed=3)
    res = et.table(trials, ["a", "b", "c"], [("a", "b"), ("a", "c")])
    ra = res["rows"]["a"]
    ok = np.array([t["success"] for t in trials if t["row"] == "a"])
    assert ra["n_trials"] == 48 and ra["n_robots"] == 4 and ra["n_demo_sets"] == 2
    assert ra["rate"] == pytest.approx(ok.mean()) and set(ra["rate_per_demo_set"]) == {0, 1}
    assert ra["dtw_torque_Nm"]["n"] == 40  # the trials without a value are left out
    assert ra["peak_force_N_max"] == 25.0

    ab = res["comparisons"][0]
    assert ab["n_pairs"] == 24  # b ran one demonstration set: only those trials pair
    a = [t for t in trials if t["row"] == "a" and t["demo_seed"] == 0]
    b = [t for t in trials if t["row"] == "b"]
    sa, sb = np.array([t["success"] for t in a]), np.array([t["success"] for t in b])
    flip = cl.cluster_sign_flip_test(sa, sb, np.array([t["robot_seed"] for t in a]))
    assert (ab["a_only"], ab["b_only"], ab["p"]) == (flip["a_only"], flip["b_only"], flip["p"])
    fa, fb = sum(t["dtw_force_N"] for t in a), sum(t["dtw_force_N"] for t in b)
    assert ab["ratio_dtw_force_N"]["estimate"] == pytest.approx(fa / fb) and ab["ratio_dtw_force_N"]["estimate"] < 1
    lo, hi = ab["ratio_dtw_force_N"]["ci95"]
    assert lo <= fa / fb <= hi
    np.testing.assert_allclose([c["p_holm"] for c in res["comparisons"]], cl.holm([c["p"] for c in res["comparisons"]]))

    rows = list(csv.DictReader(io.StringIO(ef.rows_csv(res, "development", {"a": ["adaptation=none"]}))))
    assert [r["row"] for r in rows] == ["a", "b", "c"] and rows[0]["overrides"] == "adaptation=none"
    assert float(rows[0]["rate"]) == pytest.approx(ra["rate"]) and {r["split"] for r in rows} == {"development"}
    comps = list(csv.DictReader(io.StringIO(ef.comparisons_csv(res, "development"))))
    assert float(comps[0]["p_holm"]) == pytest.approx(res["comparisons"][0]["p_holm"])
    md = ef.markdown(res, ["# t"])
    assert md.count("\n| a vs ") == 2 and "| b |" in md


def test_a_rows_mismatch_over_the_demonstrations_floor_on_all_and_on_seated_trials():
    trials = _trials("a", [0, 1], seed=4)
    for t in trials:  # each demonstration set its own floor, as lfd-eval puts it beside every trial of the set
        t["floor_force_N"], t["floor_torque_Nm"] = (0.5, 0.05) if t["demo_seed"] == 0 else (1.0, 0.04)
    row = et.table(trials, ["a"], [])["rows"]["a"]
    seated = [t for t in trials if t["success"]]
    F = lambda ts, k: sum(t[k] for t in ts)  # noqa: E731
    assert row["dtw_force_N_over_floor"]["estimate"] == pytest.approx(
        F(trials, "dtw_force_N") / F(trials, "floor_force_N")
    )
    assert row["dtw_force_N_over_floor_seated"]["estimate"] == pytest.approx(
        F(seated, "dtw_force_N") / F(seated, "floor_force_N")
    )
    with_torque = [t for t in trials if t["dtw_torque_Nm"] is not None]  # a trial without a value pairs no floor
    assert row["dtw_torque_Nm_over_floor"]["n"] == len(with_torque) == 40
    assert row["dtw_torque_Nm_over_floor"]["estimate"] == pytest.approx(
        sum(t["dtw_torque_Nm"] for t in with_torque) / sum(t["floor_torque_Nm"] for t in with_torque)
    )
    lo, hi = row["dtw_force_N_over_floor"]["ci95"]
    assert lo < row["dtw_force_N_over_floor"]["estimate"] < hi and row["floor_force_N"] == pytest.approx(0.75)
    assert ef.markdown({"rows": {"a": row}, "comparisons": []}, ["# t"]).count(" [") >= 8
    line = next(csv.DictReader(io.StringIO(ef.rows_csv({"rows": {"a": row}}, "development", {}))))
    assert float(line["dtw_torque_Nm_over_floor_seated"]) == pytest.approx(
        row["dtw_torque_Nm_over_floor_seated"]["estimate"]
    )
    # without a floor (a record of an older lfd-eval whose run is gone) the columns are empty, not zero
    bare = et.table(_trials("b", [0], seed=5), ["b"], [])
    assert np.isnan(bare["rows"]["b"]["dtw_force_N_over_floor"]["estimate"])
    assert "| - | - |" in ef.markdown(bare, ["# t"])


def test_trial_records_from_a_replay():
    T = 5
    wrench = np.zeros((2, T, 6))
    wrench[0, 2, :3] = [3.0, 4.0, 0.0]
    rep = Replay(
        t=np.arange(T) * 0.01,
        q=np.zeros((2, T, 7)),
        tau=np.zeros((2, T, 7)),
        wrench=wrench,
        box_pose=np.zeros((2, T, 7)),
        displacement=np.array([[0.001, -0.002, np.radians(2.0)], [0, 0, 0]]),
        success=np.array([True, False]),
        interventions=np.array([0, 3]),
        penetration_mm=np.array([0.1, 0.2]),
    )
    per = [
        {"wrench_rmse_dtw": {"force_N": [3.0, 4.0, 0.0], "torque_Nm": [0.0, 0.0, 0.5]}, "grip_penetration_mm": 0.3},
        {},
    ]
    rec = et.trial_records(rep, per)
    assert rec[0]["dx_mm"] == pytest.approx(1.0) and rec[0]["dyaw_deg"] == pytest.approx(2.0)
    assert rec[0]["dtw_force_N"] == pytest.approx(5.0) and rec[0]["dtw_torque_Nm"] == pytest.approx(0.5)
    assert rec[0]["peak_force_N"] == pytest.approx(5.0) and rec[1]["dtw_force_N"] is None
    assert rec[1]["success"] is False and rec[1]["interventions"] == 3
    with pytest.raises(ValueError, match="1 trials, its artefact 2"):
        et.trial_records(rep, per[:1])
