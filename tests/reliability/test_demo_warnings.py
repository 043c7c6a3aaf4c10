"""Warnings that matter, through the real ``lfd`` command on crafted demonstrations (the session's
synthetic trials, edited and written as npz recordings): a trial held 180 deg turned, a gripper
that never closes, a trial far shorter than the others. Each is one line in the regressor's
summary (``warnings``), in report.md's "Warnings" list and on stderr as ``lfd: warning: ...``;
the unedited trials give none."""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest

from tests.reliability.conftest import SMALL, lfd


def _recs(finished_run):
    from lfd.mocap.readers.c3d import read_c3d

    out = []
    for f in finished_run["c3d"]:
        r = read_c3d(f)
        out.append(dataclasses.replace(r, truth={}))
    return out


def _cols(rec, prefix):
    return [i for i, lab in enumerate(rec.labels) if lab.startswith(prefix)]


def _turned(rec):  # gripper and fingers turned 180 deg about the vertical through the gripper's centre
    Y = rec.markers.copy()
    idx = _cols(rec, "G") + _cols(rec, "F")
    c = np.nanmean(Y[:, _cols(rec, "G")], axis=1, keepdims=True)
    Rz = np.diag([-1.0, -1.0, 1.0])
    Y[:, idx] = (Y[:, idx] - c) @ Rz.T + c
    return dataclasses.replace(rec, markers=Y)


def _never_closes(rec):  # finger markers 75 mm apart throughout: 63 mm between the pads
    Y = rec.markers.copy()
    f1, f2 = _cols(rec, "F")
    mid, u = 0.5 * (Y[:, f1] + Y[:, f2]), Y[:, f1] - Y[:, f2]
    u /= np.linalg.norm(u, axis=-1, keepdims=True)
    Y[:, f1], Y[:, f2] = mid + 0.0375 * u, mid - 0.0375 * u
    return dataclasses.replace(rec, markers=Y)


def _short(rec):  # the first 4 s only: 0.57x the median of 4 s and 10 s
    n = int(np.searchsorted(rec.t, 4.0))
    keep = rec.wrench_t <= rec.t[n - 1] if rec.wrench_t is not None else None
    return dataclasses.replace(
        rec,
        t=rec.t[:n],
        markers=rec.markers[:n],
        wrench_t=None if keep is None else rec.wrench_t[keep],
        wrench=None if keep is None else rec.wrench[keep],
    )


CASES = {
    "turned": (_turned, "trials trial_00 and trial_01 hold the gripper 17"),  # 175-180 deg
    "never_closes": (_never_closes, "the gripper never closes (finger distance >= 63.0 mm"),
    "short": (_short, "lasts 4.0 s, 0.57x the median"),
}


def _run(finished_run, tmp_path, edit=None):
    from lfd.mocap.writers import write_npz

    folder = tmp_path / "demos"
    folder.mkdir()
    a, b = _recs(finished_run)
    write_npz(edit(a) if edit else a, folder / f"{a.trial}.npz")
    write_npz(b, folder / f"{b.trial}.npz")
    run_dir = tmp_path / "run"
    r = lfd(
        tmp_path,
        "demos=npz",
        f"demos.path={folder}/*.npz",
        *SMALL[4:],
        "stages=[demos,filter,regressor,analysis]",
        f"run_dir={run_dir}",
        f"cache_dir={finished_run['cache_dir']}",
    )
    assert r.returncode == 0, r.stderr[-3000:]
    return r, json.loads((run_dir / "summary.json").read_text()), (run_dir / "report.md").read_text()


@pytest.mark.parametrize("case", sorted(CASES))
def test_warning_in_summary_report_and_log(finished_run, tmp_path, case):
    edit, fragment = CASES[case]
    r, summary, report = _run(finished_run, tmp_path, edit)
    warns = summary["regressor"]["warnings"]
    assert len(warns) == 1 and fragment in warns[0], warns
    assert "\n" not in warns[0]
    logged = [x for x in r.stderr.splitlines() if x.startswith("lfd: warning: regressor: ")]
    assert logged == [f"lfd: warning: regressor: {warns[0]}"], r.stderr[-2000:]
    assert "## Warnings" in report and f"- regressor: {warns[0]}" in report


def test_ordinary_demonstrations_give_no_warning(finished_run, tmp_path):
    r, summary, report = _run(finished_run, tmp_path)
    assert summary["regressor"]["warnings"] == []
    assert "lfd: warning" not in r.stderr and "## Warnings" not in report
