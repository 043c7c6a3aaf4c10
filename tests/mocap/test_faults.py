"""One test per capture fault the filter must survive (gaps, ghosts, swaps, clocks, units, shapes),
each asserting the outcome (pose within tolerance, or the error)."""

import dataclasses
import logging

import numpy as np
import pytest

from lfd.errors import InputError
from lfd.mocap.filters import FilterParams, KabschFilter, Se3DlsFilter, Se3DlsParams


def _dls(**kw):
    return Se3DlsFilter(Se3DlsParams(**kw))


def _col(rec, name):
    return rec.labels.index(name)


def test_missing_marker_pose_from_the_rest(markers, clean_rec, pose_errors):
    rec = clean_rec
    Y = rec.markers.copy()
    Y[200:600, _col(rec, "G2")] = np.nan  # one marker gone for 3.3 s
    traj, rep = _dls().process(dataclasses.replace(rec, markers=Y), markers)
    assert traj.valid.all() and not traj.filled[200:600].any()
    assert (traj.n_markers[200:600] == 3).all() and (traj.n_markers[:200] == 4).all()
    dp, dr = pose_errors(traj, rec, np.arange(200, 600))
    assert np.sqrt(np.mean(dp**2)) < 0.5e-3 and np.degrees(np.sqrt(np.mean(dr**2))) < 0.3


def test_short_gap_interpolated_long_gap_invalid(markers, clean_rec, pose_errors):
    rec = clean_rec
    Y = rec.markers.copy()
    g = [_col(rec, n) for n in markers.gripper_names]
    Y[300:318, g[:2]] = np.nan  # 18 frames (0.15 s) with 2 gripper markers: short gap
    Y[500:600, g[1:]] = np.nan  # 100 frames (0.83 s) with 1 marker: too long
    traj, rep = _dls(max_gap_s=0.25, finger_midpoint="off").process(dataclasses.replace(rec, markers=Y), markers)
    assert traj.filled[300:318].all() and traj.valid[300:318].all() and not traj.filled[:300].any()
    assert not traj.valid[500:600].any() and traj.valid[:500].all() and traj.valid[600:].all()
    assert rep["frames_filled"] == 18 and rep["frames_rejected"] == 100
    assert np.isfinite(traj.p_R_G).all() and np.isfinite(traj.R_R_G).all()
    dp, dr = pose_errors(traj, rec, np.arange(300, 318))  # SE(3) interpolation across the gap
    assert dp.max() < 1.5e-3 and np.degrees(dr.max()) < 0.5


def test_ghost_and_outliers_rejected_by_residual(markers, clean_rec, pose_errors):
    rec = clean_rec
    rng = np.random.default_rng(0)
    Y = rec.markers.copy()
    frames = rng.choice(len(rec.t), 150, replace=False)
    which = rng.integers(0, 4, 150)
    jump = rng.normal(size=(150, 3))
    jump *= (rng.uniform(0.01, 0.08, 150) / np.linalg.norm(jump, axis=1))[:, None]  # 1-8 cm ghosts
    Y[frames, which] += jump
    bad = dataclasses.replace(rec, markers=Y)
    traj, rep = _dls().process(bad, markers)
    assert rep["markers_rejected"] == 150
    dp, dr = pose_errors(traj, rec, frames)
    assert dp.max() < 1.0e-3 and np.degrees(dr.max()) < 0.5
    # without the residual test a ghost would have moved the pose by millimetres
    raw, _ = KabschFilter(FilterParams(outlier_mm=1000)).process(bad, markers)
    assert pose_errors(raw, rec, frames)[0].max() > 5e-3


def test_swapped_labels_detected_and_fixed(markers, clean_rec, pose_errors):
    rec = clean_rec
    Y = rec.markers.copy()
    a, b = _col(rec, "G1"), _col(rec, "G3")
    Y[400:520, [a, b]] = Y[400:520][:, [b, a]]
    traj, rep = _dls().process(dataclasses.replace(rec, markers=Y), markers)
    assert rep["frames_swapped_fixed"] == 120 and rep["swap_pairs"] == {"G1<->G3": 120}
    assert rep["markers_rejected"] == 0 and (traj.n_markers[400:520] == 4).all()
    dp, dr = pose_errors(traj, rec, np.arange(400, 520))
    assert dp.max() < 1.0e-3 and np.degrees(dr.max()) < 0.5


def test_swap_not_fixable_is_flagged_as_gap(markers, clean_rec):
    """With swap fixing off, the frames are rejected (a gap), never silently wrong."""
    rec = clean_rec
    Y = rec.markers.copy()
    a, b = _col(rec, "G2"), _col(rec, "G4")
    Y[400:520, [a, b]] = Y[400:520][:, [b, a]]
    traj, rep = _dls(fix_swaps=False).process(dataclasses.replace(rec, markers=Y), markers)
    assert rep["frames_swapped_fixed"] == 0
    # dropping one of two swapped markers leaves a wrong one: no consistent subset of 3
    assert rep["frames_outlier_rejected"] == 120 and not traj.valid[400:520].any()


def test_timestamps_repaired_with_warning(markers, clean_rec, caplog, pose_errors):
    rec = clean_rec
    idx = np.arange(len(rec.t))
    idx = np.insert(idx, 100, 100)  # a duplicated frame
    idx[200], idx[201] = idx[201], idx[200]  # two frames out of order
    bad = dataclasses.replace(rec, t=rec.t[idx], markers=rec.markers[idx])
    with caplog.at_level(logging.WARNING, logger="lfd.mocap"):
        traj, rep = _dls().process(bad, markers)
    assert "1 backward step(s) sorted, 1 duplicated sample(s) dropped" in rep["notes"][0]
    assert "marker timestamps" in caplog.text
    assert np.all(np.diff(traj.t) > 0) and len(traj.t) == len(rec.t)
    dp, dr = pose_errors(traj, rec)
    assert np.sqrt(np.mean(dp**2)) < 0.3e-3


def test_timestamps_refused(markers, clean_rec):
    rec = clean_rec
    t = rec.t.copy()
    t[50] = t[49]
    bad = dataclasses.replace(rec, t=t, source="take7.c3d")
    with pytest.raises(InputError, match=r"^take7.c3d: marker timestamps not strictly increasing at sample 50"):
        _dls(timestamps="refuse").process(bad, markers)


def test_missing_configured_marker(markers, clean_rec):
    rec = clean_rec
    keep = [i for i, n in enumerate(rec.labels) if n != "G3"]
    bad = dataclasses.replace(
        rec, labels=[rec.labels[i] for i in keep], markers=rec.markers[:, keep], source="take3.csv"
    )
    with pytest.raises(InputError, match=r"^take3.csv: configured marker\(s\) G3 not in the recording"):
        _dls().process(bad, markers)
    Y = rec.markers.copy()
    Y[:, _col(rec, "F2")] = np.nan
    with pytest.raises(InputError, match="F2 never seen"):
        _dls().process(dataclasses.replace(rec, markers=Y, source="take4.csv"), markers)


def test_mm_read_as_m_caught_from_rigid_body_size(markers, clean_rec, pose_errors):
    rec = clean_rec
    bad = dataclasses.replace(rec, markers=rec.markers * 1000.0, source="take9.csv", units_note="wide CSV units m")
    with pytest.raises(
        InputError, match=r"^take9.csv: gripper markers are 1000x the configured rigid body: looks like mm read as m"
    ):
        _dls().process(bad, markers)
    back = dataclasses.replace(rec, markers=rec.markers / 1000.0, source="take9.csv")
    with pytest.raises(InputError, match="looks like m read as mm"):
        _dls().process(back, markers)
    traj, rep = _dls(units_check="fix").process(bad, markers)
    assert "rescaled by 1/1000" in rep["notes"][0] and "rescaled" in rep["units_note"]
    assert np.sqrt(np.mean(pose_errors(traj, rec)[0] ** 2)) < 0.3e-3
    wrong = dataclasses.replace(rec, markers=rec.markers * 1.7, source="take9.csv")
    with pytest.raises(InputError, match="1.7x the configured rigid body; expected ~1"):
        _dls().process(wrong, markers)


def test_bad_shapes_and_labels(markers, clean_rec):
    rec = clean_rec
    with pytest.raises(InputError, match="do not agree"):
        _dls().process(dataclasses.replace(rec, markers=rec.markers[:-1]), markers)
    lab = list(rec.labels)
    lab[5] = lab[4]
    with pytest.raises(InputError, match="labels repeated"):
        _dls().process(dataclasses.replace(rec, labels=lab), markers)


def test_receptacle_from_its_markers_with_a_ghost(markers, clean_rec):
    rec = clean_rec
    Y = rec.markers.copy()
    Y[:, _col(rec, "R2")] += [0.0, 0.03, 0.0]  # a receptacle marker knocked 3 cm for the whole trial
    traj, rep = _dls().process(dataclasses.replace(rec, markers=Y), markers)
    assert rep["receptacle"]["markers_rejected"] == 1
    np.testing.assert_allclose(traj.T_W_R, rec.truth["T_W_R"], atol=2e-4)


def test_finger_midpoint_bridges_two_marker_frames(markers, clean_rec, pose_errors):
    """With coupled fingers their midpoint is a rigid point of {G}: 2 body markers + it still fit."""
    rec = clean_rec
    Y = rec.markers.copy()
    g = [_col(rec, n) for n in markers.gripper_names]
    Y[300:318, g[:2]] = np.nan
    traj, rep = _dls().process(dataclasses.replace(rec, markers=Y), markers)
    assert rep["finger_midpoint"]["used"] and not traj.filled[300:318].any() and traj.valid.all()
    np.testing.assert_allclose(rep["finger_midpoint"]["m_G_mm"], [0, 0, -10], atol=0.1)  # synthetic.finger_points
    dp, dr = pose_errors(traj, rec, np.arange(300, 318))
    assert dp.max() < 1.0e-3 and np.degrees(dr.max()) < 0.5


def test_finger_midpoint_left_out_for_independent_fingers(markers, clean_rec, pose_errors):
    rec = clean_rec
    Y = rec.markers.copy()
    f1, f2 = _col(rec, "F1"), _col(rec, "F2")
    Y[:, f2] = Y[:, f1] + 0.5 * (Y[:, f2] - Y[:, f1])  # F2 moves half as far: the midpoint follows d
    traj, rep = _dls().process(dataclasses.replace(rec, markers=Y), markers)
    assert not rep["finger_midpoint"]["used"] and "moves" in rep["finger_midpoint"]["why_not"]
    assert np.sqrt(np.mean(pose_errors(traj, rec)[0] ** 2)) < 0.3e-3
