"""Hardening of the mocap ingestion against corrupt C3D, CSV and npz files:
corrupt C3D parameter sections, ezc3d bounded in a child, implausible / non-finite coordinates and
wrench samples, all-NaN force/torque channels.

data/ezc3d_*.c3d are the reliability engineer's reproducers (a synthetic-world C3D with one byte,
one dimension or 45 bytes of its parameter section changed): unguarded, ezc3d segfaults on the first,
allocates ~12 GB on the second and runs for minutes on the third.
"""

import dataclasses
import os
import re
import signal
import time
from pathlib import Path

import numpy as np
import pytest

from lfd.errors import InputError
from lfd.mocap import c3dcheck, faults, writers
from lfd.mocap.c3dcheck import check_c3d
from lfd.mocap.readers import c3d as c3d_reader
from lfd.mocap.readers.c3d import read_c3d, read_ezc3d
from lfd.mocap.readers.common import WRENCH
from lfd.mocap.readers.csv_export import read_csv
from lfd.mocap.readers.npz import read_npz
from lfd.sandbox import ChildFailed, can_fork, run_bounded
from lfd.types import MarkerRecording

DATA = Path(__file__).parent / "data"
REPRODUCERS = {
    "ezc3d_segfault_analog_offset.c3d": r"name b'\\x0fFFSET'",
    "ezc3d_12GB.c3d": "description length -2",
    "ezc3d_hang.c3d": "60 dimensions",
}
needs_fork = pytest.mark.skipif(not can_fork(), reason="ezc3d runs in a forked child only where fork exists")


def _one_line(e: pytest.ExceptionInfo, path) -> str:
    msg = str(e.value)
    assert "\n" not in msg and msg.startswith(f"{path}: "), msg
    return msg


@pytest.fixture
def rec(markers):
    from lfd.testing.mocap import make_recording

    r = make_recording(markers, np.random.default_rng(0), duration=1.0, dropout=0.05)
    wt = np.arange(0, 1.0 + 1e-9, 1 / 600)
    w = np.stack([np.sin(2 * np.pi * (k + 1) * wt) * (k + 1) for k in range(6)], 1)
    return dataclasses.replace(r, wrench_t=wt, wrench=w)


@pytest.fixture
def clean_c3d(rec, tmp_path) -> bytes:
    return writers.write_c3d(rec, tmp_path / "clean.c3d", truth=False).read_bytes()


# ------------------------------------------------------------------------------- C3D parameters
@pytest.mark.parametrize("name", sorted(REPRODUCERS))
def test_reproducers_are_one_line_errors_before_ezc3d(name):
    path = DATA / name
    t0 = time.perf_counter()
    with pytest.raises(InputError) as e:
        read_c3d(path)
    assert time.perf_counter() - t0 < 20  # no hang (ezc3d alone: > 150 s on ezc3d_hang.c3d)
    msg = _one_line(e, path)
    assert "not a readable C3D file" in msg and "expected" in msg
    assert re.search(REPRODUCERS[name], msg), msg


@needs_fork
def test_ezc3d_itself_is_bounded_when_the_check_is_bypassed(monkeypatch):
    """The second line of defence: the same files handed straight to ezc3d (no check) crash, blow
    the memory limit or time out in the child, never in the process; each is one InputError line."""
    monkeypatch.setattr(c3d_reader, "C3D_TIMEOUT_S", 3.0)
    expected = {
        "ezc3d_segfault_analog_offset.c3d": "crashed (SIGSEGV)",
        "ezc3d_12GB.c3d": "bad_alloc",
        "ezc3d_hang.c3d": "did not finish within",
    }
    for name, what in expected.items():
        path = DATA / name
        layout = c3dcheck.C3dLayout("intel", 0, 0, 0, None, True, 0, 0, path.stat().st_size)
        with pytest.raises(InputError) as e:
            read_ezc3d(path, layout)
        msg = _one_line(e, path)
        assert "not a readable C3D file (ezc3d" in msg and what in msg, msg


@needs_fork
def test_run_bounded_result_exception_crash_timeout_memory():
    assert run_bounded(lambda a, b: {"sum": a + b, "arr": np.arange(3)}, (2, 3), 10, 1 << 28)["sum"] == 5
    big = run_bounded(lambda: np.ones(2_000_000), (), 10, 1 << 28)  # 16 MB back through the pipe
    assert big.shape == (2_000_000,) and big.sum() == 2_000_000
    with pytest.raises(ChildFailed, match=r"ValueError: bad value"):
        run_bounded(lambda: (_ for _ in ()).throw(ValueError("bad value\nsecond line")), (), 10, 1 << 28)
    with pytest.raises(ChildFailed, match=r"crashed \(SIGSEGV\)"):
        run_bounded(lambda: os.kill(os.getpid(), signal.SIGSEGV), (), 10, 1 << 28)
    t0 = time.perf_counter()
    with pytest.raises(ChildFailed, match="did not finish within 1 s"):
        run_bounded(time.sleep, (30,), 1.0, 1 << 28)
    assert time.perf_counter() - t0 < 10
    with pytest.raises(ChildFailed, match="MemoryError"):
        run_bounded(lambda: np.ones(1 << 31), (), 10, 1 << 28)  # 16 GiB against a 256 MiB allowance


def _edit(raw: bytes, at: int, new: bytes) -> bytes:
    b = bytearray(raw)
    b[at : at + len(new)] = new
    return bytes(b)


def _param(raw: bytes, group: str, name: str):
    return check_c3d("x.c3d", raw, len(raw)).groups[group][name]


def _rewrite(raw: bytes, group: str, name: str, typ: int, dims: tuple, data: bytes) -> bytes:
    """A parameter's type, dimensions and data replaced in place; the description absorbs the change
    of length, so that the file stays well formed apart from the new value."""
    p = _param(raw, group, name)
    q = p.offset - 2 - len(p.dims)  # the type byte
    d1 = p.offset + len(p.data)
    end = d1 + 1 + raw[d1]
    body = bytes([typ & 0xFF, len(dims), *dims]) + data
    dl = end - q - len(body) - 1
    assert 0 <= dl < 128
    return raw[:q] + body + bytes([dl]) + b" " * dl + raw[end:]


def _entry_start(raw: bytes, name: str) -> int:
    """Byte offset of a parameter entry (its name-length byte), found by its name."""
    i = raw.find(name.encode(), 512)
    assert i > 0
    return i - 2


def test_check_accepts_what_the_writer_writes(clean_c3d, tmp_path):
    lay = check_c3d("x.c3d", clean_c3d, len(clean_c3d))
    assert (lay.points, lay.analog_channels, lay.analog_per_frame, lay.frames) == (10, 6, 5, 121)
    assert lay.float_format and lay.data_offset + lay.frames * lay.frame_bytes <= len(clean_c3d)
    assert lay.groups["POINT"]["LABELS"].strings()[:2] == ["G1", "G2"]
    assert lay.groups["ANALOG"]["RATE"].numbers() == [600.0]


def _int16(v: int) -> bytes:
    return int(v).to_bytes(2, "little", signed=True)


def _float32(v: float) -> bytes:
    return np.float32(v).tobytes()


CORRUPTIONS = {
    # name: (edit(raw) -> raw, fragment of the message)
    "key": (lambda r: _edit(r, 1, b"\x51"), "not the C3D key 0x50"),
    "mips": (lambda r: _edit(r, 512 + 3, bytes([86])), "MIPS"),
    "processor": (lambda r: _edit(r, 512 + 3, bytes([3])), "processor type byte 3"),
    "points_vs_header": (
        lambda r: _edit(r, _param(r, "POINT", "USED").offset, _int16(11)),
        "POINT:USED = 11 but the header says 10 points",
    ),
    "frames_vs_header": (
        lambda r: _edit(r, _param(r, "POINT", "FRAMES").offset, _int16(500)),
        "POINT:FRAMES = 500 but the header says 121 frames",
    ),
    "analog_rate": (
        lambda r: _edit(r, _param(r, "ANALOG", "RATE").offset, _float32(1e30)),
        "ANALOG:RATE / POINT:RATE = 1e+30 / 120",
    ),
    "analog_used": (
        lambda r: _edit(r, _param(r, "ANALOG", "USED").offset, _int16(7)),
        "ANALOG:USED = 7 with 5 samples per frame",
    ),
    "offset_renamed": (
        lambda r: _edit(r, _entry_start(r, "OFFSET") + 2, b"OFFSEX"),
        "ANALOG:OFFSET holds 0 value(s) for 6 channels",
    ),
    "rate_empty": (
        lambda r: _rewrite(r, "POINT", "RATE", 4, (0,), b""),
        "POINT:RATE holds 0 value(s)); expected at least 1",
    ),
    "rate_text": (lambda r: _rewrite(r, "POINT", "RATE", -1, (3,), b"120"), "POINT:RATE is text"),
    "gen_scale_nan": (lambda r: _rewrite(r, "ANALOG", "GEN_SCALE", 4, (), _float32(np.nan)), "finite numbers"),
    "offset_short": (
        lambda r: _rewrite(r, "ANALOG", "OFFSET", 2, (3,), bytes(6)),
        "ANALOG:OFFSET holds 3 value(s) for 6 channels",
    ),
    "next_pointer": (
        lambda r: _edit(
            r,
            _entry_start(r, "GEN_SCALE") + 2 + 9,
            _int16(
                int.from_bytes(r[_entry_start(r, "GEN_SCALE") + 11 : _entry_start(r, "GEN_SCALE") + 13], "little") + 1
            ),
        ),
        "is not where the entry ends",
    ),
    "name_chars": (lambda r: _edit(r, _entry_start(r, "GEN_SCALE") + 2, b"GEN SCALE"), "name b'GEN SCALE'"),
    "group_id_zero": (lambda r: _edit(r, _entry_start(r, "GEN_SCALE") + 1, b"\x00"), "group id 0"),
    "dims_too_big": (
        lambda r: _edit(r, _param(r, "POINT", "DESCRIPTIONS").offset - 2, bytes([255, 255])),
        "past the parameter section",
    ),
    "negative_dims": (lambda r: _edit(r, _param(r, "POINT", "LABELS").offset - 3, bytes([0xFE])), "-2 dimensions"),
    "data_type": (lambda r: _edit(r, _param(r, "POINT", "LABELS").offset - 4, bytes([3])), "data type 3"),
    "data_start_before_params": (lambda r: _edit(r, 16, _int16(1)), "data start block 1"),
    "header_frames": (lambda r: _edit(r, 6, _int16(200) + _int16(100)), "frames 200..100"),
}


@pytest.mark.parametrize("case", sorted(CORRUPTIONS))
def test_check_refuses_what_ezc3d_would_misread(clean_c3d, tmp_path, case):
    edit, fragment = CORRUPTIONS[case]
    path = tmp_path / f"{case}.c3d"
    path.write_bytes(edit(clean_c3d))
    with pytest.raises(InputError) as e:
        read_c3d(path)
    msg = _one_line(e, path)
    assert fragment in msg, msg


def test_labels_must_name_every_point(clean_c3d, tmp_path):
    raw = _edit(clean_c3d, _param(clean_c3d, "POINT", "USED").offset, _int16(11))
    raw = _edit(raw, 2, _int16(11))  # header word 2 agrees: 11 points, 10 labels
    path = tmp_path / "labels.c3d"
    path.write_bytes(raw)
    with pytest.raises(InputError, match="POINT:LABELS name 10 of the 11 points"):
        read_c3d(path)


def test_long_c3d_is_an_error_not_silently_cut(tmp_path):
    """ezc3d writes all frames of a >= 65535-frame recording but reads back only 65535."""
    n = 70001
    t = np.arange(n) / 100.0
    Y = np.random.default_rng(0).normal(size=(n, 1, 3))
    rec = MarkerRecording(trial="long", t=t, labels=["A"], markers=Y)
    p = writers.write_c3d(rec, tmp_path / "long.c3d", units="m", truth=False)
    assert check_c3d(p).frames is None  # the count is not in the header
    with pytest.raises(
        InputError,
        match=r"long.c3d: long C3D \(>= 65535 frames\) holding at least 699\d\d frames, ezc3d reads only 65535;",
    ):
        read_c3d(p)


# ------------------------------------------------------------------------------- coordinates
def test_missing_coordinates_bounds_and_counts():
    Y = np.zeros((4, 2, 3))
    Y[0, 0, 0] = np.inf
    Y[1, 1, 2] = 2e5  # beyond 1e5 m
    Y[2, 0, 1] = np.nan  # a partial NaN
    Y[3, 1] = np.nan  # not seen: not counted
    Y[3, 0] = [-9e4, 9e4, 0.0]  # plausible
    out, n_nf, n_big = faults.missing_coordinates(Y)
    assert (n_nf, n_big) == (2, 1)
    assert np.isnan(out[0, 0]).all() and np.isnan(out[1, 1]).all() and np.isnan(out[2, 0]).all()
    assert np.array_equal(out[3, 0], Y[3, 0]) and np.isfinite(out[0, 1]).all()


def test_csv_inf_and_absurd_cells_are_missing_and_counted(rec, tmp_path):
    p = writers.write_wide_csv(dataclasses.replace(rec, wrench=None, wrench_t=None), tmp_path / "w.csv")
    lines = p.read_text().splitlines()
    head = lines[0].split(",")
    rows = [ln.split(",") for ln in lines[1:]]
    rows[5][head.index("G2_y")] = "inf"
    rows[9][head.index("R1_z")] = "-1e200"
    p.write_text("\n".join([lines[0]] + [",".join(r) for r in rows]) + "\n")
    back = read_csv(p)
    j2, jr = back.labels.index("G2"), back.labels.index("R1")
    assert np.isnan(back.markers[5, j2]).all() and np.isnan(back.markers[9, jr]).all()
    assert np.isfinite(back.markers).sum() == np.isfinite(rec.markers).sum() - 6
    assert "1 marker sample(s) with inf/partial NaN coordinates" in back.units_note
    assert "1 marker sample(s) beyond |x| 100000 m" in back.units_note


def test_filter_boundary_counts_and_fits_survive_overflow(markers, clean_rec, pose_errors, monkeypatch):
    from lfd.mocap.filters import Se3DlsFilter, Se3DlsParams
    from lfd.mocap.fit import gauss_newton, kabsch
    from lfd.mocap.robust import clean_markers

    Y = clean_rec.markers.copy()
    Y[10, 0, 0], Y[20, 4, 1], Y[30, 6, 2] = 1e308, -1e200, np.inf  # a gripper, a finger, a receptacle marker
    bad = dataclasses.replace(clean_rec, markers=Y)
    traj, rep = Se3DlsFilter(Se3DlsParams(figures=False)).process(bad, markers)
    assert rep["coordinates_set_missing"] == 3 and traj.valid.all()
    dp, dr = pose_errors(traj, clean_rec)
    assert np.sqrt(np.mean(dp**2)) < 0.3e-3 and np.degrees(dr.max()) < 0.5
    # without that boundary the chain still gives finite valid poses (overflowed fits are no fits)
    monkeypatch.setattr(faults, "clean_coordinates", lambda r: (r, [], 0))
    with np.errstate(all="ignore"):
        traj2, rep2 = Se3DlsFilter(Se3DlsParams(figures=False)).process(bad, markers)
    ok = traj2.valid
    assert ok.sum() >= len(ok) - 1 and np.isfinite(traj2.p_R_G[ok]).all() and np.isfinite(traj2.d_G[ok]).all()
    assert rep2["markers_rejected"] >= 1
    # the fits themselves, on one absurd marker
    X = markers.gripper_points()
    Yg = clean_rec.markers[:, :4].copy()
    Yg[0, 0, 0] = 1e308
    with np.errstate(all="ignore"):
        Yc, crep, f = clean_markers(X, Yg, None, 0.002, True, markers.gripper_names)
        g = gauss_newton(X, Yg, kabsch(X, clean_rec.markers[:, :4]).T, huber=1e-3)
    assert crep.rejected[0, 0] and f.ok[0] and np.isfinite(f.T).all()
    assert np.isfinite(g.T).all() and np.isfinite(g.residual_rms[1:]).all()


# ------------------------------------------------------------------------------- the wrench bound
def test_all_nan_wrench_is_no_wrench_with_a_note(rec, tmp_path):
    nan = dataclasses.replace(rec, wrench=np.full_like(rec.wrench, np.nan))
    c = read_c3d(writers.write_c3d(nan, tmp_path / "nan.c3d", truth=False))
    assert c.wrench is None and c.wrench_t is None
    assert "force/torque channels hold no usable sample" in c.units_note and "no wrench" in c.units_note
    w = read_csv(writers.write_wide_csv(nan, tmp_path / "nan.csv", truth=False))
    assert w.wrench is None and "no usable sample" in w.units_note
    z = read_npz(writers.write_npz(nan, tmp_path / "nan.npz"))
    assert z.wrench is None and "no usable sample" in z.units_note
    # one channel dead is the same: no sample has all six components
    mz = rec.wrench.copy()
    mz[:, 5] = np.nan
    assert read_csv(writers.write_wide_csv(dataclasses.replace(rec, wrench=mz), tmp_path / "mz.csv")).wrench is None


def test_wrench_statistics_none_without_usable_samples():
    from lfd.stats.wrench import wrench_statistics

    tq = np.linspace(0, 1, 11)
    assert wrench_statistics([np.zeros(0), None], [np.zeros((0, 6)), None], tq) == (None, None)
    m, c = wrench_statistics([np.zeros(0), np.linspace(0, 1, 50)], [np.zeros((0, 6)), np.ones((50, 6))], tq)
    assert np.isfinite(m).all() and np.allclose(m, 1) and np.isfinite(c).all()


def test_wrench_glitches_dropped_corruption_refused(rec, tmp_path):
    w = rec.wrench.copy()
    w[[3, 40], 0] = [3.4e38, -2e4]  # two glitches beyond 1e4 N
    w[7, 4] = 5e3  # one beyond 1e3 N*m
    w[8, 2] = np.inf
    back = read_npz(writers.write_npz(dataclasses.replace(rec, wrench=w), tmp_path / "g.npz"))
    assert back.wrench is not None and np.isfinite(back.wrench).all()
    assert (
        np.abs(back.wrench[:, :3]).max() <= faults.MAX_FORCE_N
        and np.abs(back.wrench[:, 3:]).max() <= faults.MAX_MOMENT_NM
    )
    assert (
        "beyond |F| 10000 N / |M| 1000 N*m dropped" in back.units_note
        and "non-finite component dropped" in back.units_note
    )
    # a data block of garbage: most samples absurd -> the file is refused, by name
    junk = rec.wrench.copy()
    junk[::3] = 1e30
    p = writers.write_c3d(dataclasses.replace(rec, wrench=junk), tmp_path / "junk.c3d", moment_unit="Nm", truth=False)
    with pytest.raises(InputError) as e:
        read_c3d(p)
    msg = _one_line(e, p)
    assert "force/torque samples beyond |F| 10000 N or |M| 1000 N*m" in msg and "wrong units?" in msg


def test_tare_ignores_dropped_samples(rec, tmp_path):
    w = rec.wrench + 5.0
    w[0] = np.nan  # the first sample (inside the tare window) lost
    p = writers.write_c3d(dataclasses.replace(rec, wrench=w), tmp_path / "tare.c3d", moment_unit="Nm", truth=False)
    back = read_c3d(p, tare_s=0.05)
    assert np.isfinite(back.wrench).all()


def test_npz_text_arrays_are_input_errors(tmp_path):
    p = tmp_path / "text.npz"
    np.savez(p, t=np.arange(3) / 120, labels=np.array(["G1"]), markers=np.full((3, 1, 3), "abc"))
    with pytest.raises(InputError, match=r"text.npz: npz array 'markers' has dtype <U3; expected numbers"):
        read_npz(p)


def test_other_writer_empty_analog_scale(tmp_path):
    """The pure-python ``c3d`` package writes ANALOG:SCALE and ANALOG:OFFSET empty (dimension 0);
    ezc3d indexes them per channel and segfaults. Without analog channels its files read fine."""
    c3d = pytest.importorskip("c3d")

    def write(analog: int) -> Path:
        w = c3d.Writer(point_rate=100.0, analog_rate=1000.0 if analog else 100.0, point_scale=-0.01)
        w.set_point_labels(["A", "B", "C"])
        if analog:
            w.set_analog_labels(list(WRENCH))
        rng = np.random.default_rng(0)
        frames = []
        for _ in range(20):
            p = np.zeros((3, 5))
            p[:, :3] = rng.normal(size=(3, 3)) * 100
            frames.append((p, rng.normal(size=(analog, 10)) if analog else np.zeros((0, 0))))
        w.add_frames(frames)
        path = tmp_path / f"pkg{analog}.c3d"
        with open(path, "wb") as h:
            w.write(h)
        return path

    ok = read_c3d(write(0))
    assert ok.markers.shape == (20, 3, 3) and ok.labels == ["A", "B", "C"]
    p = write(6)
    with pytest.raises(InputError) as e:
        read_c3d(p)
    assert "ANALOG:SCALE holds 0 value(s) for 6 channels" in _one_line(e, p)
