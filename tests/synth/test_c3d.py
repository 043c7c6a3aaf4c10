"""C3D files: an independent reader (pure-python ``c3d``) sees the same markers and analog channels."""

from __future__ import annotations

import c3d as pyc3d
import numpy as np
import pytest

from lfd.errors import InputError
from lfd.synth.c3dio import ANALOG_LABELS, read_c3d, write_c3d


@pytest.fixture(scope="module")
def written(world_and_trial, tmp_path_factory):
    from lfd.synth.demos import receptacle_corners_W

    world, _, rec, _ = world_and_trial
    path = tmp_path_factory.mktemp("c3d") / "trial_00.c3d"
    write_c3d(path, rec, corners_W=receptacle_corners_W(world.task))
    return path, rec, world


@pytest.mark.filterwarnings("ignore:incomplete reading of data blocks")  # ezc3d pads the last block
def test_pure_python_reader_gives_the_same_markers_and_analogs(written):
    path, rec, _ = written
    with open(path, "rb") as f:
        r = pyc3d.Reader(f)
        assert r.point_rate == pytest.approx(125.0) and r.analog_rate == pytest.approx(1000.0)
        assert [s.strip() for s in r.point_labels] == rec.labels
        assert [s.strip() for s in r.analog_labels] == list(ANALOG_LABELS)
        assert r.get("POINT:UNITS").string_value.strip() == "mm"
        units = [s.strip() for s in r.get("ANALOG:UNITS").string_array]
        assert units == ["N", "N", "N", "Nmm", "Nmm", "Nmm"]
        pts, ana = [], []
        for _, p, a in r.read_frames():
            pts.append(p.copy())
            ana.append(a.copy())
    pts = np.stack(pts)  # (n, M, 5): x y z residual cameras
    ana = np.concatenate(ana, axis=1).T  # (K, 6)
    assert pts.shape[:2] == rec.markers.shape[:2]
    seen = pts[:, :, 3] >= 0
    assert np.array_equal(seen, ~np.isnan(rec.markers[..., 0])), "occlusions are stored as invalid points"
    assert np.allclose(pts[:, :, :3][seen] / 1000.0, rec.markers[seen], atol=1e-7)
    w = ana.copy()
    w[:, 3:] /= 1000.0  # N*mm -> N*m
    assert w.shape == rec.wrench.shape
    assert np.allclose(w, rec.wrench, atol=1e-5)


def test_own_reader_round_trips_in_si_units(written):
    path, rec, _ = written
    back = read_c3d(path)
    assert back.labels == rec.labels
    assert np.array_equal(np.isnan(back.markers), np.isnan(rec.markers))
    assert np.nanmax(np.abs(back.markers - rec.markers)) < 1e-7
    assert np.allclose(back.wrench, rec.wrench, atol=1e-6) and np.allclose(back.wrench_t, rec.wrench_t)
    assert np.allclose(back.t, rec.t)
    assert "mm -> m" in back.units_note


def test_force_platform_parameters_let_ezc3d_compute_the_force(written):
    """ezc3d's own force-platform module reads our FORCE_PLATFORM group: force in {W} = R_W_R F_R."""
    import ezc3d

    path, rec, world = written
    c = ezc3d.c3d(str(path), extract_forceplat_data=True)
    pf = c["data"]["platform"][0]
    R = world.T_W_R[:3, :3]
    assert np.allclose(pf["force"].T, rec.wrench[:, :3] @ R.T, atol=1e-4)
    assert np.allclose(pf["moment"].T / 1000.0, rec.wrench[:, 3:] @ R.T, atol=1e-5)


def test_project_c3d_reader_agrees_when_present(written):
    pytest.importorskip("ezc3d")
    from lfd.mocap.readers.c3d import read_c3d as project_read_c3d

    path, rec, _ = written
    back = project_read_c3d(path)
    assert back.labels == rec.labels
    assert np.array_equal(np.isnan(back.markers), np.isnan(rec.markers))
    assert np.nanmax(np.abs(back.markers - rec.markers)) < 1e-7
    assert np.allclose(back.wrench, rec.wrench, atol=1e-6)


def test_unreadable_file_is_an_input_error(tmp_path):
    bad = tmp_path / "x.c3d"
    bad.write_bytes(b"not a c3d file at all" * 10)
    with pytest.raises(InputError, match="x.c3d"):
        read_c3d(bad)
    with pytest.raises(InputError, match="not found"):
        read_c3d(tmp_path / "missing.c3d")
