"""Readers: round trips through every format, SI conversion, wrench channels, truth, bad files."""

import dataclasses

import numpy as np
import pytest

from lfd import registry
from lfd.errors import InputError
from lfd.mocap import writers
from lfd.mocap.readers.c3d import read_c3d
from lfd.mocap.readers.common import WRENCH
from lfd.mocap.readers.csv_export import read_csv
from lfd.mocap.readers.npz import read_npz
from tests.helpers import stage_context


@pytest.fixture
def rec(markers):
    from lfd.testing.mocap import make_recording

    r = make_recording(markers, np.random.default_rng(0), duration=1.0, dropout=0.1)
    wt = np.arange(0, 1.0 + 1e-9, 1 / 1200)
    w = np.stack([np.sin(2 * np.pi * (k + 1) * wt) * (k + 1) for k in range(6)], 1)
    return dataclasses.replace(r, wrench_t=wt, wrench=w)


def _same_markers(a, b, atol):
    assert a.labels == b.labels
    assert np.array_equal(np.isnan(a.markers), np.isnan(b.markers))
    np.testing.assert_allclose(a.markers, b.markers, atol=atol, equal_nan=True)
    np.testing.assert_allclose(a.t, b.t, atol=1e-6)


def test_c3d_round_trip_mm_with_analog_wrench(rec, tmp_path):
    p = writers.write_c3d(rec, tmp_path / "take1.c3d", units="mm")
    back = read_c3d(p)
    _same_markers(back, rec, 1e-6)
    assert back.trial == "take1" and back.source == str(p)
    assert "POINT:UNITS mm -> m" in back.units_note and "Nmm" not in back.units_note
    assert len(back.wrench_t) == 121 * 10 and back.wrench.shape == (1210, 6)  # 10 analog samples per frame
    ref = np.stack([np.interp(back.wrench_t, rec.wrench_t, rec.wrench[:, k]) for k in range(6)], 1)
    np.testing.assert_allclose(back.wrench, ref, atol=1e-4)  # moments were Nmm in the file
    np.testing.assert_allclose(back.truth["T_W_G"], rec.truth["T_W_G"])
    # explicit channel map, sign and tare
    forces = {k: k for k in WRENCH}
    b2 = read_c3d(p, forces=forces, wrench_sign=-1.0, tare_s=0.0)
    np.testing.assert_allclose(b2.wrench, -back.wrench)
    with pytest.raises(InputError, match="'Fq' .*not in ANALOG:LABELS"):
        read_c3d(p, forces={**forces, "Fx": "Fq"})


def test_c3d_units_override_and_metres(rec, tmp_path):
    p = writers.write_c3d(dataclasses.replace(rec, wrench=None, wrench_t=None), tmp_path / "m.c3d", units="m")
    back = read_c3d(p)
    _same_markers(back, rec, 1e-6)
    assert back.wrench is None and back.units_note.startswith("POINT:UNITS m")
    forced = read_c3d(p, units="mm")
    np.testing.assert_allclose(forced.markers, rec.markers * 1e-3, atol=1e-9, equal_nan=True)
    assert "overridden" in forced.units_note


def test_csv_wide_and_motive_round_trip(rec, tmp_path):
    p = writers.write_wide_csv(rec, tmp_path / "wide.csv", units="m")
    back = read_csv(p)
    _same_markers(back, rec, 1e-8)
    assert back.wrench.shape == (len(rec.t), 6)
    back_mm = read_csv(writers.write_wide_csv(rec, tmp_path / "wide_mm.csv", units="mm"), units="mm")
    _same_markers(back_mm, rec, 1e-8)
    q = writers.write_motive_csv(rec, tmp_path / "motive.csv", units="mm")
    m = read_csv(q)
    _same_markers(m, rec, 1e-8)  # mm -> m and Y-up -> z-up undone; "Gripper:G1" -> "G1"
    assert "Millimeters" in m.units_note and "Y-up -> z-up" in m.units_note
    assert sorted(m.truth) == sorted(rec.truth)


def test_npz_round_trip(rec, tmp_path):
    p = writers.write_npz(rec, tmp_path / "a.npz", units="mm")
    back = read_npz(p)
    _same_markers(back, rec, 1e-12)
    np.testing.assert_array_equal(back.wrench, rec.wrench)
    np.testing.assert_allclose(back.truth["T_R_G"], rec.truth["T_R_G"])
    assert back.units_note == "npz units mm -> m (x0.001)"


def test_bad_files_one_line_errors(rec, tmp_path):
    c = writers.write_c3d(rec, tmp_path / "t.c3d")
    raw = c.read_bytes()
    (tmp_path / "trunc.c3d").write_bytes(raw[: len(raw) // 3])
    with pytest.raises(
        InputError, match=r"trunc.c3d: truncated C3D: the header promises 121 frames, the file holds \d+$"
    ) as e:
        read_c3d(tmp_path / "trunc.c3d")
    assert "\n" not in str(e.value)
    (tmp_path / "head.c3d").write_bytes(raw[:700])  # cut inside the parameter section
    with pytest.raises(InputError, match=r"head.c3d: (not a readable C3D file|truncated C3D)"):
        read_c3d(tmp_path / "head.c3d")
    (tmp_path / "junk.c3d").write_bytes(b"\x00\x01junk" * 50)
    with pytest.raises(InputError, match="junk.c3d: not a readable C3D file"):
        read_c3d(tmp_path / "junk.c3d")
    w = writers.write_wide_csv(rec, tmp_path / "w.csv")
    lines = w.read_text().splitlines()
    (tmp_path / "cut.csv").write_text("\n".join(lines[:-1] + [lines[-1][: len(lines[-1]) // 2]]))
    with pytest.raises(InputError, match=r"cut.csv: last row \d+ has \d+ of \d+ columns \(truncated or corrupt file\)"):
        read_csv(tmp_path / "cut.csv")
    (tmp_path / "text.csv").write_text(lines[0] + "\n" + lines[1].replace(lines[1].split(",")[2], "abc", 1) + "\n")
    with pytest.raises(InputError, match="'abc' is not a number"):
        read_csv(tmp_path / "text.csv")
    (tmp_path / "bin.csv").write_bytes(b"\xff\xfe\x00garbage")
    with pytest.raises(InputError, match="bin.csv: not a text CSV file"):
        read_csv(tmp_path / "bin.csv")
    (tmp_path / "x.npz").write_bytes(b"PK\x03\x04broken")
    with pytest.raises(InputError, match="x.npz: not a readable npz"):
        read_npz(tmp_path / "x.npz")
    np.savez(tmp_path / "y.npz", t=np.arange(3.0))
    with pytest.raises(InputError, match=r"y.npz: npz lacks \['labels', 'markers'\]"):
        read_npz(tmp_path / "y.npz")


def test_registered_readers_glob_and_stage_result(rec, tmp_path):
    for i in range(3):
        writers.write_c3d(dataclasses.replace(rec, trial=f"t{i}"), tmp_path / f"take{i}.c3d")
    section = registry.validate_section("demos", {"name": "c3d", "path": str(tmp_path / "*.c3d")})
    ctx = stage_context(tmp_path / "run", demos=section)
    res = registry.build("demos", section)(ctx)
    recs = res.artefacts["recordings"]
    assert [r.trial for r in recs] == ["take0", "take1", "take2"]
    assert res.summary["trials"] == 3 and res.summary["truth"] == [True] * 3 and res.summary["name"] == "c3d"
    with pytest.raises(InputError, match=r"demos.path='.*nothing\*.csv': no csv files match"):
        registry.build("demos", {"name": "csv", "path": str(tmp_path / "nothing*.csv")})(ctx)


@pytest.mark.parametrize("conf", ["c3d", "csv", "npz"])
def test_composed_options_validate(conf):
    from tests.helpers import composed

    section = composed("demos", conf)
    assert registry.validate_section("demos", section).name == conf


@pytest.mark.parametrize("fmt", ["c3d", "wide", "motive", "npz"])
def test_recorded_span_is_the_duration_the_reader_finds(rec, tmp_path, fmt):
    """The memory pre-flight's duration of a recording (header, first and last rows only) is the one the
    reader finds when it reads the whole file; the demonstrations' common one is the shortest trial's."""
    short = dataclasses.replace(rec, t=rec.t[: len(rec.t) // 2], markers=rec.markers[: len(rec.t) // 2])
    write = {
        "c3d": lambda r, p: writers.write_c3d(r, p),
        "wide": writers.write_wide_csv,
        "motive": writers.write_motive_csv,
        "npz": writers.write_npz,
    }[fmt]
    ext = {"wide": "csv", "motive": "csv"}.get(fmt, fmt)
    for name, r in (("long", rec), ("short", short)):
        write(r, tmp_path / f"{name}.{ext}")
    source = "csv" if ext == "csv" else ext
    params = registry.validate_section("demos", {"name": source, "path": str(tmp_path / f"*.{ext}")})
    read = registry.build("demos", params).read(tmp_path / f"short.{ext}")
    n, span = params.recorded_span()
    assert n == 2
    assert span == pytest.approx(read.t[-1] - read.t[0], abs=1e-6)
    assert span < rec.t[-1] - rec.t[0] - 0.1
