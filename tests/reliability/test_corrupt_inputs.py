"""Corrupt and fuzzed inputs through the real ``lfd`` command: one clear line, nonzero exit, and the
results of an earlier run in the same run directory left byte-identical.

Raw material: the synthetic world's C3D files of the session's finished run (``finished_run``),
corrupted here with ezc3d (parameters, data) or at the byte level, and wide CSVs written from them.
Every bad file goes through ``lfd demos=c3d|csv demos.path=FILE stages=[demos,filter,regressor]``
into a copy of the finished run's directory.
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, event, given, settings
from hypothesis import strategies as st

from tests.reliability.conftest import SMALL, artefact, lfd, run_results


# ---------------------------------------------------------------------------- file makers
def _c3d_edit(src: Path, dst: Path, fn) -> Path:
    import ezc3d

    c = ezc3d.c3d(str(src))
    fn(c)
    c.write(str(dst))
    return dst


def _set_points(c, fn):
    p = np.array(c["data"]["points"])
    fn(p)
    c["data"]["points"] = p


def _units_m(c):  # millimetre data labelled as metres
    c["parameters"]["POINT"]["UNITS"]["value"] = ["m"]


def _nan_all(c):
    _set_points(c, lambda p: p.__setitem__((slice(0, 3),), np.nan))


def _g1_missing(c):  # G1 is the first label of the synthetic world's layout
    assert c["parameters"]["POINT"]["LABELS"]["value"][0] == "G1"
    _set_points(c, lambda p: p.__setitem__((slice(0, 3), 0), np.nan))


def _bytes(src: Path, dst: Path, fn) -> Path:
    dst.write_bytes(fn(src.read_bytes()))
    return dst


def _garbage_params(raw: bytes) -> bytes:  # the header block intact, the parameter section random
    b = bytearray(raw)
    b[512:2512] = np.random.default_rng(3).integers(0, 256, 2000, dtype=np.uint8).tobytes()
    return bytes(b)


def _garbage_second_half(raw: bytes) -> bytes:
    b = bytearray(raw)
    h = len(b) // 2
    b[h:] = np.random.default_rng(0).integers(0, 256, len(b) - h, dtype=np.uint8).tobytes()
    return bytes(b)


C3D_CASES = {
    # name: (maker(src, dst) -> path, fragment of the message, stage the error comes from)
    "empty": (lambda s, d: _bytes(s, d, lambda r: b""), "empty", "demos"),
    "garbage": (
        lambda s, d: _bytes(
            s, d, lambda r: np.random.default_rng(1).integers(0, 256, len(r), dtype=np.uint8).tobytes()
        ),
        "not a readable C3D",
        "demos",
    ),
    "truncated": (lambda s, d: _bytes(s, d, lambda r: r[: len(r) // 2]), "truncated", "demos"),
    "header_only": (lambda s, d: _bytes(s, d, lambda r: r[:300]), "not a readable C3D", "demos"),
    "garbage_parameters": (lambda s, d: _bytes(s, d, _garbage_params), "not a readable C3D", "demos"),
    # the second half of the file random: valid floats up to 3e38 in the markers and the wrench
    "garbage_data": (lambda s, d: _bytes(s, d, _garbage_second_half), "force/torque samples beyond", "demos"),
    "mm_labelled_as_m": (lambda s, d: _c3d_edit(s, d, _units_m), "mm read as m", "filter"),
    "nan_everywhere": (lambda s, d: _c3d_edit(s, d, _nan_all), "never seen", "filter"),
    "marker_missing_throughout": (lambda s, d: _c3d_edit(s, d, _g1_missing), "G1", "filter"),
}


def _wide_csv(src: Path, dst: Path, *, units="m", edit=None) -> Path:
    from lfd.mocap.readers.c3d import read_c3d
    from lfd.mocap.writers import write_wide_csv

    rec = read_c3d(src)
    rec.truth = {}
    write_wide_csv(rec, dst, units=units, truth=False)
    if edit:
        lines = dst.read_text().splitlines()
        dst.write_text("\n".join(edit(lines)) + "\n")
    return dst


def _cells(fn):
    """Edit every data cell: fn(row, column name, text) -> text."""

    def edit(lines):
        head = lines[0].split(",")
        return [lines[0]] + [
            ",".join(fn(i, head[j], c) for j, c in enumerate(ln.split(","))) for i, ln in enumerate(lines[1:])
        ]

    return edit


def _drop_columns(prefix):
    def edit(lines):
        head = lines[0].split(",")
        keep = [j for j, h in enumerate(head) if not h.startswith(prefix)]
        return [",".join(ln.split(",")[j] for j in keep) for ln in lines]

    return edit


CSV_CASES = {
    "empty": (lambda s, d: _bytes(s, d, lambda r: b""), "empty file", "demos"),
    "wrong_header": (lambda s, d: (d.write_text("foo,bar,baz\n1,2,3\n4,5,6\n"), d)[1], "no time column", "demos"),
    "header_only": (lambda s, d: _wide_csv(s, d, edit=lambda ls: ls[:1]), "0 data row", "demos"),
    "not_a_number": (
        lambda s, d: _wide_csv(s, d, edit=_cells(lambda i, h, c: "abc" if (i, h) == (7, "G2_y") else c)),
        "'abc' is not a number",
        "demos",
    ),
    "truncated_row": (
        lambda s, d: (_wide_csv(s, d), d.write_text(d.read_text()[: len(d.read_text()) // 2]), d)[2],
        "truncated",
        "demos",
    ),
    "binary": (lambda s, d: _bytes(s, d, lambda r: r[:5000]), "not a text CSV", "demos"),
    "inf_everywhere": (
        lambda s, d: _wide_csv(s, d, edit=_cells(lambda i, h, c: c if h == "time" else "inf")),
        "never seen",
        "filter",
    ),
    "mm_read_as_m": (lambda s, d: _wide_csv(s, d, units="mm"), "mm read as m", "filter"),
    "marker_absent": (lambda s, d: _wide_csv(s, d, edit=_drop_columns("G1_")), "G1 not in the recording", "filter"),
}


def _check_one_line(r: subprocess.CompletedProcess, path: Path, fragment: str) -> str:
    assert r.returncode == 1, (r.returncode, r.stderr[-2000:])
    lines = [ln for ln in r.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1, r.stderr[-3000:]
    line = lines[0]
    assert line.startswith("lfd: ") and "Traceback" not in r.stderr
    assert str(path) in line, line
    assert fragment in line, line
    return line


STAGES = ("demos", "filter", "regressor")


def _run_bad(finished_run, earlier_run, tmp_path, fmt, case):
    maker, fragment, failing = (C3D_CASES if fmt == "c3d" else CSV_CASES)[case]
    src = finished_run["c3d"][0]
    folder = tmp_path / "in"
    folder.mkdir()
    bad = maker(src, folder / f"bad.{fmt}")
    run_dir, before = earlier_run
    r = lfd(
        tmp_path,
        f"demos={fmt}",
        f"demos.path={bad}",
        *SMALL[4:],
        "stages=[demos,filter,regressor]",
        f"run_dir={run_dir}",
    )
    _check_one_line(r, bad, fragment)
    # the stage that failed never finished: no "done" line for it, nothing after it ran
    assert f"[lfd] {failing:<12} done" not in r.stdout
    for later in STAGES[STAGES.index(failing) + 1 :]:
        assert f"[lfd] {later:<12}" not in r.stdout
    return run_dir, before, failing


@pytest.mark.parametrize("case", sorted(C3D_CASES))
def test_bad_c3d_one_line_nonzero_exit_earlier_results_kept(finished_run, earlier_run, tmp_path, case):
    run_dir, before, failing = _run_bad(finished_run, earlier_run, tmp_path, "c3d", case)
    _check_kept(run_dir, before, failing)


@pytest.mark.parametrize("case", sorted(CSV_CASES))
def test_bad_csv_one_line_nonzero_exit_earlier_results_kept(finished_run, earlier_run, tmp_path, case):
    run_dir, before, failing = _run_bad(finished_run, earlier_run, tmp_path, "csv", case)
    _check_kept(run_dir, before, failing)


def _check_kept(run_dir: Path, before: dict, failing: str) -> None:
    """Every file of the earlier run (summary, artefacts of all stages, figures) is byte-identical,
    also when the failing stage comes after stages that finished for the new config: those may only
    ADD their results, in folders of their own (artefacts/<stage>/<hash>/)."""
    assert "summary.json" in before
    after = run_results(run_dir)
    assert {k: after.get(k) for k in before} == before
    old_dirs = {str(Path(k).parent) for k in before}
    for new in set(after) - set(before):
        assert failing != "demos", new  # a reader failure writes nothing at all
        assert new.startswith("artefacts/") and str(Path(new).parent) not in old_dirs, new


def test_earlier_run_still_resumes_after_a_failed_run(finished_run, earlier_run, tmp_path):
    """After a reader failure the earlier config reruns from the same run_dir with every stage cached."""
    run_dir, before = earlier_run
    bad = tmp_path / "bad.c3d"
    bad.write_bytes(b"")
    r = lfd(
        tmp_path, "demos=c3d", f"demos.path={bad}", *SMALL[4:], "stages=[demos,filter,regressor]", f"run_dir={run_dir}"
    )
    assert r.returncode == 1
    again = lfd(
        tmp_path,
        *SMALL,
        "stages=[demos,filter,regressor]",
        f"run_dir={run_dir}",
        f"cache_dir={finished_run['cache_dir']}",
    )
    assert again.returncode == 0, again.stderr[-2000:]
    for s in STAGES:
        assert f"[lfd] {s:<12} cached" in again.stdout
    assert {k: v for k, v in run_results(run_dir).items() if k != "summary.json"} == {
        k: v for k, v in before.items() if k != "summary.json"
    }


def test_demos_path_matching_nothing(tmp_path, earlier_run):
    run_dir, before = earlier_run
    r = lfd(tmp_path, "demos=c3d", f"demos.path={tmp_path}/nowhere/*.c3d", "stages=[demos]", f"run_dir={run_dir}")
    assert r.returncode == 1
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and "demos.path=" in lines[0] and "no c3d files match" in lines[0]
    assert run_results(run_dir) == before


# ---------------------------------------------------------------------------- known crash of ezc3d
def _analog_offset_renamed(raw: bytes) -> bytes:
    """The ANALOG:OFFSET parameter's name corrupted by one byte (a valid file otherwise)."""
    b = bytearray(raw)
    i = b.find(b"OFFSET")
    assert i > 0
    b[i] = 0x0F
    return bytes(b)


def test_c3d_without_analog_offset_is_one_line_not_a_segfault(finished_run, tmp_path):
    bad = _bytes(finished_run["c3d"][0], tmp_path / "bad.c3d", _analog_offset_renamed)
    r = lfd(tmp_path, "demos=c3d", f"demos.path={bad}", "stages=[demos]", f"run_dir={tmp_path / 'run'}")
    _check_one_line(r, bad, str(bad))


def _fuzz(mode: str, n: int, folder: Path) -> dict:
    """Run the fuzz child; returns {"ok", "input_error", "other": [...], "died": None | {...}}."""
    root = Path(__file__).resolve().parents[2]
    r = subprocess.run(
        [sys.executable, "-m", "tests.reliability.c3d_fuzz_child", mode, str(n), str(folder)],
        cwd=root,
        capture_output=True,
        text=True,
        timeout=300,
    )
    recs = [json.loads(ln) for ln in r.stdout.splitlines() if ln.startswith("{")]
    done = {d["k"]: d for d in recs if "result" in d}
    tried = [d for d in recs if d.get("try")]
    out = {
        "ok": sum(d["result"] == "ok" for d in done.values()),
        "input_error": sum(d["result"] == "input_error" for d in done.values()),
        "other": [d for d in done.values() if d["result"] == "other"],
        "died": None,
    }
    if r.returncode != 0:
        last = tried[-1] if tried else {}
        out["died"] = {"returncode": r.returncode, "file": last.get("file"), "stderr": r.stderr[-500:]}
    return out


@pytest.mark.parametrize("mode", ["data", "truncate"])
def test_c3d_fuzz_data_bytes_and_truncation(tmp_path, mode):
    """150 corruptions of a small C3D (random bytes in the data section; the file cut anywhere):
    each reads cleanly or raises one InputError line naming the file, never anything else, never a
    crash or hang (the child process is bounded: 4 s per file, 3 GiB of address space)."""
    res = _fuzz(mode, 150, tmp_path)
    assert res["died"] is None, res["died"]
    assert res["other"] == [], res["other"][:3]
    assert res["ok"] + res["input_error"] == 150
    if mode == "truncate":
        assert res["input_error"] >= 140, res  # a cut file is an error (bar a cut in the trailing padding)


def test_c3d_fuzz_parameter_section(tmp_path):
    """60 runs of random bytes in the parameter section: a clean read or one InputError line each."""
    res = _fuzz("params", 60, tmp_path)
    assert res["died"] is None, res["died"]
    assert res["other"] == [], res["other"][:3]


# ---------------------------------------------------------------------------- CSV fuzz, in process
TOKENS = ["", "nan", "NaN", "inf", "-inf", "1e30", "-1e30", "0", "abc", "1,2", '"', "1e-320", " ", "\t3"]


@pytest.fixture(scope="module", params=["wide", "motive"])
def small_csv(request, tmp_path_factory):
    """(lines, number of header lines) of a clean 1 s recording in either CSV layout."""
    from lfd.mocap.writers import write_motive_csv, write_wide_csv
    from lfd.testing.mocap import make_recording
    from lfd.world.markers import MarkersConfig

    rec = make_recording(MarkersConfig(), np.random.default_rng(1), duration=1.0, trial="x", dropout=0.0)
    write = write_wide_csv if request.param == "wide" else write_motive_csv
    lines = write(rec, tmp_path_factory.mktemp("csv") / "clean.csv", truth=False).read_text().splitlines()
    n_head = 1 if request.param == "wide" else next(i for i, ln in enumerate(lines) if ln.startswith("Frame,")) + 1
    return lines, n_head


HEADER_TOKENS = [
    "",
    "time",
    "G1_x",
    "G1_w",
    "Fx",
    "x",
    "_x",
    "G1__x",
    "Marker",
    "Rigid Body",
    "Gripper:G9",
    "Position",
    "Rotation",
    "Frame",
    "Format Version",
    "Length Units",
    "Meters",
    "Inches",
    "X",
    "W",
]


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(
    edits=st.lists(
        st.tuples(st.integers(0, 10**6), st.integers(0, 10**6), st.sampled_from(TOKENS)), min_size=1, max_size=40
    ),
    cut=st.one_of(st.none(), st.integers(0, 10**6)),
    header_edits=st.lists(
        st.tuples(st.integers(0, 10), st.integers(0, 60), st.sampled_from(HEADER_TOKENS)), max_size=3
    ),
)
def test_csv_fuzz_reader_and_filter_fail_only_with_input_error(small_csv, tmp_path, edits, cut, header_edits):
    """Wide and Motive CSVs with random cells replaced by odd tokens, header cells renamed, the text
    cut anywhere: reading and filtering either succeed with finite poses on the valid frames or
    raise one InputError line naming the file; no other exception."""
    from lfd.errors import InputError
    from lfd.mocap.filters import Se3DlsFilter, Se3DlsParams
    from lfd.mocap.readers.csv_export import read_csv
    from lfd.world.markers import MarkersConfig

    lines, n_head = small_csv
    head = [ln.split(",") for ln in lines[:n_head]]
    for r, c, tok in header_edits:
        row = head[r % n_head]
        if row:
            row[c % len(row)] = tok
    rows = [ln.split(",") for ln in lines[n_head:]]
    for i, j, tok in edits:
        row = rows[i % len(rows)]
        row[j % len(row)] = tok
    text = "\n".join([",".join(r) for r in head] + [",".join(r) for r in rows]) + "\n"
    if cut is not None:
        text = text[: cut % (len(text) + 1)]
    path = tmp_path / "fuzz.csv"
    path.write_text(text)
    try:
        rec = read_csv(path)
        traj, _ = Se3DlsFilter(Se3DlsParams(figures=False)).process(rec, MarkersConfig())
    except InputError as e:
        msg = str(e)
        event(f"InputError: {msg.replace(str(path), 'FILE')[:48]}")
        assert "\n" not in msg and (str(path) in msg or msg.startswith(("demos.", "markers.", "filter."))), msg
        return
    event("filtered")
    ok = np.asarray(traj.valid, bool)
    assert np.isfinite(traj.p_R_G[ok]).all() and np.isfinite(traj.R_R_G[ok]).all()


def test_one_huge_coordinate_does_not_poison_the_trajectory():
    from lfd.mocap.filters import Se3DlsFilter, Se3DlsParams
    from lfd.testing.mocap import make_recording
    from lfd.world.markers import MarkersConfig

    rec = make_recording(MarkersConfig(), np.random.default_rng(1), duration=1.0, trial="x", dropout=0.0)
    rec.markers[0, 0, 0] = 1e308  # one glitched sample of G1
    traj, _ = Se3DlsFilter(Se3DlsParams(figures=False)).process(rec, MarkersConfig())
    ok = np.asarray(traj.valid, bool)
    assert ok.sum() >= len(ok) - 1
    assert np.isfinite(traj.p_R_G[ok]).all()


def test_all_nan_wrench_is_an_error_or_no_wrench(finished_run, tmp_path):
    wrench = {"Fx", "Fy", "Fz", "Mx", "My", "Mz"}
    bad = _wide_csv(
        finished_run["c3d"][0], tmp_path / "nan_wrench.csv", edit=_cells(lambda i, h, c: "nan" if h in wrench else c)
    )
    run_dir = tmp_path / "run"
    r = lfd(
        tmp_path, "demos=csv", f"demos.path={bad}", *SMALL[4:], "stages=[demos,filter,regressor]", f"run_dir={run_dir}"
    )
    if r.returncode:
        _check_one_line(r, bad, "")
        return
    with np.load(artefact(run_dir, "regressor", "reference.npz")) as z:
        for k in ("wrench_mean", "wrench_cov"):
            assert k not in z.files or np.isfinite(z[k]).all(), k


@settings(max_examples=80, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(
    n=st.integers(0, 30),
    m=st.integers(0, 12),
    t_shape=st.sampled_from(["ok", "2d", "short", "none"]),
    markers_dims=st.sampled_from([(None, None, 3), (None, None, 2), (None,), (None, None, 3, 1)]),
    dtype=st.sampled_from(["f8", "f4", "i4", "bool"]),
    units=st.sampled_from([None, "m", "mm", "ft", ""]),
    labels=st.sampled_from(["ok", "ints", "short", "none", "2d"]),
    fill=st.sampled_from([0.0, np.nan, np.inf, 1e30]),
    corrupt=st.one_of(st.none(), st.integers(0, 10**6)),
)
def test_npz_fuzz_reader_and_filter_fail_only_with_input_error(
    tmp_path, n, m, t_shape, markers_dims, dtype, units, labels, fill, corrupt
):
    """npz files with odd shapes, dtypes, units, labels, fill values or corrupt bytes."""
    from lfd.errors import InputError
    from lfd.mocap.filters import FilterParams, KabschFilter
    from lfd.mocap.readers.npz import read_npz
    from lfd.world.markers import MarkersConfig

    lay = MarkersConfig()
    names = list(lay.all_names)[: max(m, 0)]
    rng = np.random.default_rng(n * 31 + m)
    shape = tuple(n if i == 0 else (len(names) if i == 1 else d) for i, d in enumerate(markers_dims))
    arr = {"markers": (rng.normal(size=shape) * 0.3 + (fill if fill else 0)).astype(dtype)}
    if t_shape != "none":
        t = np.arange(n) / 120.0
        arr["t"] = {"ok": t, "2d": t[:, None], "short": t[: n // 2]}[t_shape]
    if labels != "none":
        arr["labels"] = {
            "ok": np.array(names, dtype="U8"),
            "ints": np.arange(len(names)),
            "short": np.array(names[:-1], dtype="U8"),
            "2d": np.array(names, dtype="U8")[None],
        }[labels]
    if units is not None:
        arr["units"] = np.array(units)
    path = tmp_path / "fuzz.npz"
    np.savez(path, **arr)
    if corrupt is not None:
        b = bytearray(path.read_bytes())
        b[corrupt % len(b)] ^= 0xFF
        path.write_bytes(bytes(b))
    try:
        rec = read_npz(path)
        traj, _ = KabschFilter(FilterParams(figures=False)).process(rec, lay)
    except InputError as e:
        msg = str(e)
        assert "\n" not in msg and (str(path) in msg or msg.startswith(("demos.", "markers.", "filter."))), msg
        return
    ok = np.asarray(traj.valid, bool)
    assert np.isfinite(traj.p_R_G[ok]).all()
