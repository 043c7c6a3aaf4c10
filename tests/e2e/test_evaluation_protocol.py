"""lfd-eval end to end: a tiny pre-registered table (2 robots x 2 rows, smoke size, development split)
through the real pipeline; its table's numbers are the statistics of the trials it wrote."""

import csv
import json
import subprocess
import sys

import numpy as np
import pytest

import lfd
from lfd.analysis import clustered as cl
from lfd.studies import haptic_floor
from tests.conftest import ROOT

TINY = """\
description: two calibrations on two robots
robots: 2
demo_sets: 1
trials: 2
rows:
  - name: cal
    overrides: [calibration=joint_offsets]
  - name: nocal
    overrides: [calibration=none]
comparisons:
  - [cal, nocal]
"""


def _eval(*args, timeout=900):
    return subprocess.run(
        [sys.executable, "-m", "lfd.studies.evaluation", *args],
        check=False,
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=timeout,
    )


def _csv(path):
    with open(path) as fh:
        return list(csv.DictReader(fh))


@pytest.mark.slow
def test_tiny_table_end_to_end(tmp_path):
    table = tmp_path / "tiny.yaml"
    table.write_text(TINY)
    out = tmp_path / "eval"
    args = ["--table", str(table), "--size", "smoke", "--set", f"cache_dir={tmp_path / 'cache'}", "--out", str(out)]
    r = _eval(*args)
    assert r.returncode == 0, r.stderr[-3000:]
    for f in ("evaluation.md", "evaluation.csv", "evaluation.json", "comparisons.csv", "trials.csv"):
        assert (out / f).is_file(), f

    trials = _csv(out / "trials.csv")
    assert len(trials) == 2 * 2 * 2 and {t["split"] for t in trials} == {"development"}
    assert {t["robot_seed"] for t in trials} == {"0", "1"} and {t["demo_seed"] for t in trials} == {"0"}
    assert all(t["displacement_seed"] == t["robot_seed"] for t in trials)  # development: the robot's own seed
    disp = {(t["row"], t["robot_seed"], t["trial"]): (t["dx_mm"], t["dy_mm"]) for t in trials}
    assert all(disp[("cal", rb, i)] == disp[("nocal", rb, i)] for rb in "01" for i in "01")  # paired trials
    assert disp[("cal", "0", "0")] != disp[("cal", "1", "0")]  # each robot its own displacements

    rows = {r["row"]: r for r in _csv(out / "evaluation.csv")}
    assert set(rows) == {"cal", "nocal"} and {r["split"] for r in rows.values()} == {"development"}
    for name, row in rows.items():  # recompute the row's numbers from its trials
        mine = [t for t in trials if t["row"] == name]
        ok = np.array([t["success"] == "True" for t in mine])
        robots = np.array([int(t["robot_seed"]) for t in mine])
        assert int(row["successes"]) == ok.sum() and float(row["rate"]) == pytest.approx(ok.mean())
        rate = cl.clustered_rate(ok, robots)
        assert [float(row["rate_ci_lo"]), float(row["rate_ci_hi"])] == pytest.approx(rate["ci95"])
        lo = min(cl.wilson_bounds(int(ok[robots == rb].sum()), int((robots == rb).sum()))[0] for rb in (0, 1))
        assert float(row["min_robot_wilson_lo"]) == pytest.approx(lo)
        dtw = np.array([float(t["dtw_force_N"]) for t in mine])
        assert float(row["dtw_force_N"]) == pytest.approx(dtw.mean())
        assert float(row["peak_force_N_max"]) == pytest.approx(max(float(t["peak_force_N"]) for t in mine))

        # beside it the demonstrations' own mismatch (each against the others), one value per demonstration set
        floors = np.array([float(t["floor_force_N"]) for t in mine])
        assert np.all(floors > 0) and np.ptp(floors) == 0
        assert float(row["dtw_force_N_over_floor"]) == pytest.approx(dtw.sum() / floors.sum())

    (comp,) = _csv(out / "comparisons.csv")
    a = np.array([t["success"] == "True" for t in trials if t["row"] == "cal"])
    b = np.array([t["success"] == "True" for t in trials if t["row"] == "nocal"])
    g = np.array([int(t["robot_seed"]) for t in trials if t["row"] == "cal"])
    flip = cl.cluster_sign_flip_test(a, b, g)
    assert (int(comp["a_only"]), int(comp["b_only"])) == (flip["a_only"], flip["b_only"])
    assert float(comp["p"]) == pytest.approx(flip["p"]) and float(comp["p_holm"]) == pytest.approx(flip["p"])
    fa = np.array([float(t["dtw_force_N"]) for t in trials if t["row"] == "cal"])
    fb = np.array([float(t["dtw_force_N"]) for t in trials if t["row"] == "nocal"])
    assert float(comp["ratio_dtw_force_N"]) == pytest.approx(fa.sum() / fb.sum())

    doc = json.loads((out / "evaluation.json").read_text())
    assert doc["protocol"]["split"] == "development" and doc["protocol"]["robot_seeds"] == [0, 1]
    assert all(r["split"] == "development" for r in doc["rows"].values())
    md = (out / "evaluation.md").read_text()
    assert "development split" in md and "| cal |" in md and "| cal vs nocal |" in md

    # the upstream stages ran once: each robot's folder took them from the copy, rows reran only what they change
    (fit,) = [p for p in (out / "runs").iterdir() if p.is_dir()]
    for cell in ("robot-0", "robot-1"):
        stages = lfd.load_run(fit / cell).summary["stages"]
        assert stages["placement"]["cached"] and stages["demos"]["cached"], stages

    records = sorted((out / "records").glob("*.json"))
    before = {p: p.stat().st_mtime_ns for p in records}
    r = _eval(*args, "--resume")  # every job finished: nothing reruns, the same table
    assert r.returncode == 0, r.stderr[-3000:]
    assert {p: p.stat().st_mtime_ns for p in records} == before
    assert {r["row"]: r for r in _csv(out / "evaluation.csv")} == rows

    floor = haptic_floor.floor_means(str(fit / "robot-0"))
    assert float(trials[0]["floor_force_N"]) == pytest.approx(floor["force_N"])
    assert float(trials[0]["floor_torque_Nm"]) == pytest.approx(floor["torque_Nm"])
    # a record of an lfd-eval before the floor: the table takes it from the job's run folder
    rec = json.loads(records[1].read_text())
    records[1].write_text(json.dumps({k: v for k, v in rec.items() if k != "demo_floor"}))

    # --interim reports the finished jobs only, runs nothing, and says so in its title
    records[0].unlink()
    r = _eval(*args, "--interim")
    assert r.returncode == 0, r.stderr[-3000:]
    assert not records[0].exists()
    interim = _csv(out / "interim" / "trials.csv")
    assert len(interim) == len(trials) - 2  # one job (2 trials) missing
    assert {t["floor_force_N"] for t in interim} == {trials[0]["floor_force_N"]}
    assert json.loads(records[1].read_text())["demo_floor"] == floor  # kept for a resume without the runs
    assert "interim, 3 of 4 jobs finished" in (out / "interim" / "evaluation.md").read_text()
