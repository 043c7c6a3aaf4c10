"""The replay's outcome statistics on constructed populations whose answer is known: attribution,
bootstrap coverage, phase alignment, the haptic signatures, the deterministic displacement sweep,
the seeds' pooling by lfd-aggregate."""

import json
import subprocess
import sys
from pathlib import Path

import numpy as np

from lfd.analysis.alignment import dtw_onto, phase_aligned_comparison
from lfd.analysis.attribution import attribution, logistic_fit, success_by_level
from lfd.analysis.bootstrap import bootstrap_auc, bootstrap_ci, bootstrap_diff_ci
from lfd.analysis.outcomes import outcome_statistics, to_table
from lfd.analysis.signatures import landing_statistics, signature_columns, tau_z_statistics
from lfd.sim.config import Displacement
from lfd.sim.displacement import sample_displacements, sweep_axes


def _population(n=400, seed=0):
    rng = np.random.default_rng(seed)
    d = {"dx_mm": rng.normal(0, 3, n), "dy_mm": rng.normal(0, 3, n), "dyaw_deg": rng.normal(0, 5, n)}
    return d, np.abs(d["dy_mm"]) < 3.0  # only y decides


def test_attribution_names_the_only_component_that_decides():
    comps, success = _population()
    a = attribution(comps, success)
    auc = {k: v["auc_abs"]["estimate"] for k, v in a["components"].items()}
    assert auc["dy_mm"] > 0.99 and abs(auc["dx_mm"] - 0.5) < 0.08 and abs(auc["dyaw_deg"] - 0.5) < 0.08
    assert a["decisive"] == "dy_mm"
    lo, hi = a["components"]["dx_mm"]["auc_abs"]["ci95"]
    assert lo < 0.5 < hi  # the irrelevant component's interval covers "no effect"
    assert a["components"]["dy_mm"]["auc_abs"]["ci95"][0] > 0.95
    js = a["joint_logistic"]["per_sd"]
    assert js["dy_mm"] < -5 * max(abs(js["dx_mm"]), abs(js["dyaw_deg"]))


def test_logistic_fit_recovers_a_known_success_curve():
    rng = np.random.default_rng(1)
    x = np.abs(rng.normal(0, 3, 3000))
    y = rng.random(3000) < 1 / (1 + np.exp(-(6.0 - 2.0 * x)))  # c50 = 3 mm
    fit = logistic_fit(x[:, None], y)
    assert abs(fit["coef"][0] + 2.0) < 0.3 and abs(fit["intercept"] - 6.0) < 0.9
    a = attribution({"dy_mm": np.where(rng.random(3000) < 0.5, x, -x)}, y)
    assert abs(a["components"]["dy_mm"]["logistic"]["c50"] - 3.0) < 0.2
    assert not a["components"]["dy_mm"]["logistic"]["separated"]


def test_bootstrap_interval_covers_the_mean_at_its_stated_rate():
    rng = np.random.default_rng(2)
    cover = [
        (lambda r: r["ci95"][0] <= 1.0 <= r["ci95"][1])(bootstrap_ci(rng.normal(1.0, 2.0, 40), n_boot=400, seed=i))
        for i in range(300)
    ]
    assert 0.90 <= np.mean(cover) <= 0.98  # 95 % nominal; percentile intervals run a little narrow at n = 40
    diff = [
        (lambda r: r["ci95"][0] <= 0.5 <= r["ci95"][1])(
            bootstrap_diff_ci(rng.normal(1.5, 1, 30), rng.normal(1.0, 1, 25), n_boot=400, seed=i)
        )
        for i in range(200)
    ]
    assert 0.89 <= np.mean(diff) <= 0.99
    same = bootstrap_ci(np.arange(10.0), seed=3)
    assert same == bootstrap_ci(np.arange(10.0), seed=3)  # a fixed seed: the summary is reproducible
    assert bootstrap_ci([1.0])["ci95"] == [None, None] and bootstrap_ci([])["estimate"] is None


def test_bootstrap_auc_matches_the_pairwise_definition_and_brackets_it():
    rng = np.random.default_rng(4)
    s = rng.normal(0, 1, 60)
    pos = s + rng.normal(0, 1, 60) > 0
    r = bootstrap_auc(s, pos)
    pairs = (s[pos][:, None] > s[~pos][None]).mean()
    assert abs(r["estimate"] - pairs) < 1e-12 and r["ci95"][0] < r["estimate"] < r["ci95"][1]
    assert bootstrap_auc(s, np.ones(60, bool))["estimate"] is None


def _demo_wrench(t):
    W = np.zeros((len(t), 6))
    W[:, 2] = -8 * np.exp(-(((t - 4.0) / 0.4) ** 2)) - 3 * np.exp(-(((t - 7.0) / 0.3) ** 2))
    W[:, 3] = 0.2 * np.exp(-(((t - 4.2) / 0.5) ** 2))
    W[:, 5] = 0.1 * np.sin(2 * np.pi * (t - 6.0) / 2.0) * ((t > 6.0) & (t < 8.0))
    return W


def test_phase_alignment_maps_a_time_shifted_copy_onto_the_original():
    t = np.arange(0, 10, 0.01)
    W = _demo_wrench(t)
    shifted = _demo_wrench(t - 0.4)  # the replay reaches every event 0.4 s late
    back = dtw_onto(t, W, t, shifted)
    inner = (t > 1.0) & (t < 9.0)
    assert np.max(np.abs(back[inner] - W[inner])) < 0.3 < np.max(np.abs(shifted[inner] - W[inner]))
    phases = {"insert": (3.0, 5.0), "twist": (6.0, 8.0)}
    c = phase_aligned_comparison(t, W, t, shifted[None], phases)
    for ph in phases:
        assert c["dtw"][ph]["Fz"] < 0.25 * c["clock"][ph]["Fz"] or c["clock"][ph]["Fz"] < 1e-9
    assert c["dtw"]["twist"]["Mz"] < 0.25 * c["clock"]["twist"]["Mz"]
    assert phase_aligned_comparison(t, W, t, shifted[None], None) is None


def _replays(n=40, seed=5):
    """Seated trials twist {R} (|M_z| 0.1 N m in the twist window), failures jam on the rim at landing
    (F_z -12 N) at a box offset y whose side M_x = y F_z tells."""
    rng = np.random.default_rng(seed)
    t = np.arange(0, 10, 0.01)
    success = np.arange(n) % 2 == 0
    W = rng.normal(0, 0.01, (n, len(t), 6))
    box = np.zeros((n, len(t), 7))
    tw, land = (t >= 6) & (t <= 8), (t >= 3) & (t <= 5)
    y = rng.choice([-1, 1], n) * rng.uniform(1e-3, 3e-3, n)
    for i in range(n):
        W[i, tw, 5] += (0.1 if success[i] else 0.02) * np.sin(np.pi * (t[tw] - 6) / 2)
        fz = -12.0 if not success[i] else -4.0
        W[i, land, 2] += fz * np.exp(-(((t[land] - 4) / 0.2) ** 2))
        W[i, land, 3] += y[i] * W[i, land, 2]
        box[i, :, 1] = y[i]
    return t, W, box, success, {"insert": (3.0, 4.5), "settle": (4.5, 5.0), "twist": (6.0, 8.0)}


def test_signatures_are_defined_statistics_with_intervals():
    t, W, box, success, phases = _replays()
    cols = signature_columns(t, W, box, phases)
    tz = tau_z_statistics(cols, success, (6.0, 8.0))
    assert tz["twist_mean_abs_Mz"]["auc_seated"]["estimate"] == 1.0
    d = tz["twist_mean_abs_Mz"]["difference"]
    assert 0 < d["ci95"][0] < d["estimate"] < d["ci95"][1]
    land = landing_statistics(cols, success, (3.0, 5.0))
    ns = land["landing_min_Fz"]["not_seated"]
    assert ns["ci95"][0] <= -11.5 and ns["ci95"][1] >= -12.5 and abs(ns["estimate"] + 12) < 0.3
    assert land["failures_at_or_below_-10N"]["estimate"] == 1.0
    side = land["mx_gives_side_y"]["failures"]  # M_x = y F_z: at -12 N far above the noise
    assert side["estimate"] == 1.0 and side["n"] == 20 and land["mx_gives_side_y"]["all"]["estimate"] > 0.9
    # no twist phase (a demonstrator who does not twist): the same moments (settle to open) stand in
    held = signature_columns(t, W, box, {"insert": (3.0, 4.5), "settle": (4.5, 6.0), "open": (6.0, 8.0)})
    assert tau_z_statistics(held, success)["twist_mean_abs_Mz"]["auc_seated"]["estimate"] == 1.0
    assert np.allclose(held["twist_peak_abs_Mz"][success], cols["twist_peak_abs_Mz"][success])
    # and without any such phases only the whole-trial statistics, said so
    no_tw = tau_z_statistics(signature_columns(t, W, box, {"insert": (3.0, 4.5)}), success)
    assert no_tw["twist_mean_abs_Mz"] is None and no_tw["trial_peak_abs_Mz"]["seated"]["n"] == 20 and no_tw["note"]


def test_sweep_displacement_is_deterministic_one_axis_block_at_a_time():
    cfg = Displacement(distribution="sweep", pos_mm=4.0, yaw_deg=6.0, levels=5)
    a = sample_displacements(cfg, 20, np.random.default_rng(0))
    assert np.array_equal(a, sample_displacements(cfg, 20, np.random.default_rng(99)))
    axes = sweep_axes(cfg, 20)
    assert axes == ["x"] * 5 + ["y"] * 5 + ["yaw"] * 5 + ["xyz"] * 5
    assert np.allclose(a[:5, 0] * 1e3, [-4, -2, 0, 2, 4]) and np.all(a[:5, 1:] == 0)
    assert np.allclose(np.rad2deg(a[10:15, 2]), [-6, -3, 0, 3, 6]) and np.all(a[10:15, :2] == 0)
    assert np.allclose(a[15:, 0] * 1e3 / 4, np.rad2deg(a[15:, 2]) / 6) and np.allclose(a[15:, 0], a[15:, 1])
    succ = np.abs(a[:, 1]) < 3e-3  # a window in y only
    table = to_table(
        {
            "success": succ.tolist(),
            "dx_mm": a[:, 0] * 1e3,
            "dy_mm": a[:, 1] * 1e3,
            "dyaw_deg": np.rad2deg(a[:, 2]),
            "axis": axes,
        }
    )
    sv = outcome_statistics(table, {"dx_mm": 4.0, "dy_mm": 4.0, "dyaw_deg": 6.0})["success_vs_displacement"]
    assert sv["mode"] == "sweep" and [r["from"] for r in sv["y"]] == [-4, -2, 0, 2, 4]
    assert [r["successes"] for r in sv["y"]] == [0, 1, 1, 1, 0] and all(r["rate"] == 1 for r in sv["x"])
    assert [r["from"] for r in sv["combined"]] == [-1, -0.5, 0, 0.5, 1]


def test_success_by_level_bins_random_values():
    rng = np.random.default_rng(6)
    v = rng.normal(0, 1, 100)
    rows = success_by_level(v, v > 0, n_bins=5)
    assert len(rows) == 5 and sum(r["n"] for r in rows) == 100 and rows[0]["rate"] == 0 and rows[-1]["rate"] == 1


def test_aggregate_pools_the_trials_of_the_seeds(tmp_path):
    """Three seeds of one configuration: lfd-aggregate's outcome file has one record over all their trials."""
    t, W, box, success, phases = _replays(n=12)
    for seed in range(3):
        job = tmp_path / str(seed)
        (job / ".hydra").mkdir(parents=True)
        (job / ".hydra" / "overrides.yaml").write_text(f"- seed={seed}\n")
        comps, succ = _population(12, seed)
        cols = {"success": succ.tolist(), **comps, "axis": [None] * 12, **signature_columns(t, W, box, phases)}
        summary = {
            "stages": {"replay": {"seconds": 1.0}},
            "replay": {"success_rate": float(succ.mean()), "n_trials": 12},
            "analysis": {
                "per_trial": to_table(cols),
                "scales": {"dx_mm": 3.0, "dy_mm": 3.0, "dyaw_deg": 5.0},
                "windows": {"twist": [6.0, 8.0], "landing": [3.0, 5.0]},
            },
        }
        (job / "summary.json").write_text(json.dumps(summary))
    exe = Path(sys.executable).with_name("lfd-aggregate")
    r = subprocess.run([str(exe), str(tmp_path)], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    pooled = json.loads((tmp_path / "aggregate_outcomes.json").read_text())
    assert len(pooled) == 1 and pooled[0]["n_trials"] == 36 and len(pooled[0]["jobs"]) == 3
    out = pooled[0]["outcomes"]
    assert (
        out["attribution"]["components"]["dy_mm"]["auc_abs"]["n"][0]
        + out["attribution"]["components"]["dy_mm"]["auc_abs"]["n"][1]
        == 36
    )
    assert out["tau_z"]["twist_mean_abs_Mz"]["seated"]["n"] + out["tau_z"]["twist_mean_abs_Mz"]["not_seated"]["n"] == 36
    md = (tmp_path / "aggregate_outcomes.md").read_text().splitlines()
    assert "### What decides success" in md and "## What decides success" not in md
