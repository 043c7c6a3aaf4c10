"""Recording-level checks and repairs: labels, timestamps, units (from the rigid body's size).

Each problem either is repaired with a note (returned, and logged as a warning) or raises
``InputError`` with one line naming the file (or trial) and what is wrong.
"""

from __future__ import annotations

import dataclasses
import logging
from itertools import combinations

import numpy as np

from lfd.errors import InputError
from lfd.types import MarkerRecording

log = logging.getLogger("lfd.mocap")

# Plausibility bounds (SI, after the reader's unit conversion). A value beyond them is a glitch or a
# garbage float (a corrupt file), never a measurement:
# * |coordinate| <= 1e5 m: 1000x the largest capture volume (~100 m), so that a recording in mm read
#   as m keeps all its markers and still reaches ``check_units`` ("mm read as m"); far below where
#   the fits' squares overflow (|x| ~ 1e154) and where float64 loses sub-mm resolution (~1e12 m).
# * |F| <= 1e4 N and |M| <= 1e3 N*m per component: 50x what a 6-axis sensor for hand-held
#   insertion measures (ATI Mini45: 580 N / 20 N*m) and above the overload rating of any such
#   sensor; a hand-held demonstration cannot produce more.
MAX_COORD_M = 1e5
MAX_FORCE_N = 1e4
MAX_MOMENT_NM = 1e3
MAX_BAD_WRENCH_FRACTION = 0.01  # more implausible wrench samples than this (and > 10): the file is corrupt
MAX_BAD_WRENCH_SAMPLES = 10  # up to this many are dropped as glitches whatever the fraction


def missing_coordinates(Y: np.ndarray) -> tuple[np.ndarray, int, int]:
    """Marker samples (N, M, 3) with a non-finite or implausible (|x| > MAX_COORD_M) coordinate -> NaN.

    Returns (cleaned copy, samples with +-inf or a partial NaN, samples beyond the bound); samples
    already all-NaN (not seen) are not counted.
    """
    Y = np.array(Y, float, copy=True)
    fin = np.isfinite(Y)
    unseen = np.isnan(Y).all(-1)
    nonfinite = ~fin.all(-1) & ~unseen
    with np.errstate(invalid="ignore"):
        big = fin.all(-1) & (np.abs(np.where(fin, Y, 0.0)) > MAX_COORD_M).any(-1)
    Y[nonfinite | big] = np.nan
    return Y, int(nonfinite.sum()), int(big.sum())


def coordinates_note(n_nonfinite: int, n_big: int) -> str:
    parts = []
    if n_nonfinite:
        parts.append(f"{n_nonfinite} marker sample(s) with inf/partial NaN coordinates")
    if n_big:
        parts.append(f"{n_big} marker sample(s) beyond |x| {MAX_COORD_M:g} m (implausible)")
    return " and ".join(parts) + " set missing" if parts else ""


def clean_coordinates(rec: MarkerRecording) -> tuple[MarkerRecording, list[str], int]:
    """The filter's boundary: ``missing_coordinates`` on an in-memory recording; (rec, notes, count)."""
    Y, n_nf, n_big = missing_coordinates(np.asarray(rec.markers, float))
    if not (n_nf or n_big):
        return rec, [], 0
    note = coordinates_note(n_nf, n_big)
    log.warning("%s: %s", where(rec), note)
    return dataclasses.replace(rec, markers=Y), [note], n_nf + n_big


def clean_wrench(wrench_t, wrench, name: str) -> tuple[np.ndarray | None, np.ndarray | None, list[str]]:
    """Drop wrench samples with a non-finite component or beyond the plausibility bounds.

    Returns (wrench_t, wrench, notes). No usable sample left (an F/T channel set that is all NaN,
    say): (None, None) and a note -- the trial is treated as having no wrench. More than
    ``MAX_BAD_WRENCH_FRACTION`` of the samples (and more than ``MAX_BAD_WRENCH_SAMPLES``)
    implausible: InputError (a corrupt data block or wrong units), naming ``name``; fewer are
    dropped as glitches, with a note.
    """
    if wrench is None or wrench_t is None:
        return None, None, []
    t = np.asarray(wrench_t, float)
    w = np.asarray(wrench, float)
    if w.ndim != 2 or w.shape[1] != 6 or t.shape != (w.shape[0],):
        raise InputError(f"{name}: wrench shape {w.shape} / wrench_t shape {t.shape}; expected (K, 6) and (K,)")
    fin = np.isfinite(w).all(1) & np.isfinite(t)
    with np.errstate(invalid="ignore"):
        a = np.abs(np.where(np.isfinite(w), w, 0.0))
    big = fin & ((a[:, :3] > MAX_FORCE_N).any(1) | (a[:, 3:] > MAX_MOMENT_NM).any(1))
    n, n_nf, n_big = len(w), int((~fin).sum()), int(big.sum())
    if n_big > max(MAX_BAD_WRENCH_FRACTION * n, MAX_BAD_WRENCH_SAMPLES):
        worst = float(a[big].max())
        raise InputError(
            f"{name}: {n_big} of {n} force/torque samples beyond |F| {MAX_FORCE_N:g} N or |M| "
            f"{MAX_MOMENT_NM:g} N*m (up to {worst:.3g}; corrupt data or wrong units?); expected a "
            "plausible wrench in N and N*m"
        )
    keep = fin & ~big
    notes = []
    if keep.sum() < 2:
        notes.append(
            f"force/torque channels hold no usable sample ({n_nf} of {n} non-finite, {n_big} implausible): "
            "trial treated as having no wrench"
        )
        log.warning("%s: %s", name, notes[-1])
        return None, None, notes
    if n_nf:
        notes.append(f"{n_nf} of {n} wrench samples with a non-finite component dropped")
    if n_big:
        notes.append(f"{n_big} of {n} wrench samples beyond |F| {MAX_FORCE_N:g} N / |M| {MAX_MOMENT_NM:g} N*m dropped")
    if not notes:
        return wrench_t, wrench, []
    return t[keep], w[keep], notes


def where(rec: MarkerRecording) -> str:
    return rec.source or f"trial {rec.trial}"


def check_shapes(rec: MarkerRecording) -> None:
    t, Y = np.asarray(rec.t), np.asarray(rec.markers)
    if t.ndim != 1 or Y.ndim != 3 or Y.shape[2] != 3 or Y.shape[0] != t.shape[0] or Y.shape[1] != len(rec.labels):
        raise InputError(
            f"{where(rec)}: markers shape {Y.shape} / t shape {t.shape} / {len(rec.labels)} labels "
            "do not agree; expected t (N,), markers (N, M, 3) with M labels"
        )
    if t.size < 2:
        raise InputError(f"{where(rec)}: {t.size} frame(s); expected at least 2")
    if not np.all(np.isfinite(t)):
        raise InputError(
            f"{where(rec)}: {int((~np.isfinite(t)).sum())} non-finite timestamps; expected finite times in s"
        )
    if len(set(rec.labels)) != len(rec.labels):
        dup = sorted({n for n in rec.labels if rec.labels.count(n) > 1})
        raise InputError(f"{where(rec)}: marker labels repeated: {', '.join(dup)}; expected unique labels")


def check_labels(rec: MarkerRecording, required: list[str]) -> None:
    missing = [n for n in required if n not in rec.labels]
    if missing:
        raise InputError(
            f"{where(rec)}: configured marker(s) {', '.join(missing)} not in the recording; "
            f"it has {', '.join(rec.labels) or 'no labels'} (check markers.* or the export)"
        )
    Y = np.asarray(rec.markers)
    never = [n for n in required if not np.isfinite(Y[:, rec.labels.index(n)]).any()]
    if never:
        raise InputError(
            f"{where(rec)}: configured marker(s) {', '.join(never)} never seen (no finite sample); "
            "expected at least some frames with them"
        )


def _repair_clock(t: np.ndarray, what: str, name: str, policy: str) -> tuple[np.ndarray | None, str]:
    """Index array that makes ``t`` strictly increasing (None if it already is) and a note."""
    d = np.diff(t)
    if np.all(d > 0):
        return None, ""
    n_back, n_dup = int((d < 0).sum()), int((d == 0).sum())
    if policy == "refuse":
        i = int(np.flatnonzero(d <= 0)[0])
        raise InputError(
            f"{name}: {what} not strictly increasing at sample {i + 1} "
            f"(t={t[i]:.6g} then {t[i + 1]:.6g}; {n_back} backward, {n_dup} duplicated); "
            "expected increasing timestamps (or set filter.timestamps=repair)"
        )
    order = np.argsort(t, kind="stable")
    ts = t[order]
    keep = np.concatenate([[True], np.diff(ts) > 0])  # first of each duplicated timestamp
    note = f"{what}: {n_back} backward step(s) sorted, {int((~keep).sum())} duplicated sample(s) dropped"
    return order[keep], note


def repair_timestamps(rec: MarkerRecording, policy: str = "repair") -> tuple[MarkerRecording, list[str]]:
    notes = []
    idx, note = _repair_clock(np.asarray(rec.t, float), "marker timestamps", where(rec), policy)
    if idx is not None:
        rec = dataclasses.replace(rec, t=np.asarray(rec.t)[idx], markers=np.asarray(rec.markers)[idx])
        notes.append(note)
    if rec.wrench_t is not None and rec.wrench is not None and len(rec.wrench_t) > 1:
        idx, note = _repair_clock(np.asarray(rec.wrench_t, float), "wrench timestamps", where(rec), policy)
        if idx is not None:
            rec = dataclasses.replace(rec, wrench_t=np.asarray(rec.wrench_t)[idx], wrench=np.asarray(rec.wrench)[idx])
            notes.append(note)
    for n in notes:
        log.warning("%s: %s", where(rec), n)
    return rec, notes


def size_ratio(Y: np.ndarray, X: np.ndarray) -> float:
    """Median over marker pairs of (observed distance / configured distance); NaN if unknown."""
    ratios = []
    for a, b in combinations(range(len(X)), 2):
        dl = np.linalg.norm(X[a] - X[b])
        if dl < 1e-6:
            continue
        obs = np.linalg.norm(Y[:, a] - Y[:, b], axis=-1)
        obs = obs[np.isfinite(obs)]
        if obs.size:
            ratios.append(np.median(obs) / dl)
    return float(np.median(ratios)) if ratios else float("nan")


def _fmt_ratio(s: float) -> str:
    return f"{s:.0f}" if s >= 10 else f"{s:.3g}"


def check_units(
    rec: MarkerRecording, bodies: dict[str, tuple[list[str], np.ndarray]], policy: str = "error"
) -> tuple[MarkerRecording, list[str]]:
    """Compare each rigid body's observed size with its configured size.

    A ratio near 1000 means millimetres were read as metres; near 1/1000 the reverse. ``policy``:
    ``error`` (InputError), ``fix`` (rescale and note it) or ``off``. Any other ratio outside
    [0.8, 1.25] is an error: the layout does not match the recording.
    """
    if policy == "off":
        return rec, []
    Y = np.asarray(rec.markers, float)
    for body, (names, X) in bodies.items():
        cols = [rec.labels.index(n) for n in names]
        s = size_ratio(Y[:, cols], X)
        if not np.isfinite(s) or 0.8 <= s <= 1.25:
            continue
        for factor, unit_read, unit_real in (
            (1000.0, "m", "mm"),
            (1e-3, "mm", "m"),
            (100.0, "m", "cm"),
            (0.01, "cm", "m"),
        ):
            if 0.8 <= s / factor <= 1.25:
                if policy == "fix":
                    note = (
                        f"{body} rigid body {_fmt_ratio(s)}x its configured size: coordinates "
                        f"rescaled by 1/{factor:g} ({unit_real} read as {unit_read})"
                    )
                    log.warning("%s: %s", where(rec), note)
                    m = Y / factor
                    units_note = "; ".join(x for x in (rec.units_note, note) if x)
                    rec2, more = check_units(dataclasses.replace(rec, markers=m, units_note=units_note), bodies, policy)
                    return rec2, [note, *more]
                raise InputError(
                    f"{where(rec)}: {body} markers are {_fmt_ratio(s)}x the configured rigid body: "
                    f"looks like {unit_real} read as {unit_read} ({rec.units_note or 'no unit conversion noted'}); "
                    "fix the reader's units or set filter.units_check=fix"
                )
        raise InputError(
            f"{where(rec)}: {body} markers ({', '.join(names)}) are {_fmt_ratio(s)}x the configured rigid body; "
            "expected ~1 (check markers.* positions or the recording's units)"
        )
    return rec, []
