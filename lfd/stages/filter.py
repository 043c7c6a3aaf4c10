"""The filter stage: every trial's MarkerRecording -> PoseTrajectory in {R}, quality and figures;
and its task frames (``task_frames``, lfd.mocap.frames: {B0} with box markers, and {R}) with their covariance."""

from __future__ import annotations

import time

import numpy as np

from lfd import registry
from lfd.mocap import plots
from lfd.mocap.filters import FilterParams, KabschFilter
from lfd.mocap.frames import frames_summary, task_frames
from lfd.stage import StageResult, StageSpec
from lfd.types import MarkerRecording, PoseTrajectory


def _pooled_rms(reports: list[dict], key: str) -> float | None:
    vals = [(r[key], r.get("frames_evaluated", 0)) for r in reports if key in r and np.isfinite(r[key])]
    if not vals:
        return None
    n = sum(w for _, w in vals)
    return float(np.sqrt(sum(v * v * w for v, w in vals) / max(n, 1)))


def filter_recordings(
    filt, recs: list[MarkerRecording], markers, progress=None
) -> tuple[list[PoseTrajectory], list[dict]]:
    trajs, reports = [], []
    it = progress(recs, desc="filter") if progress else recs
    for rec in it:
        traj, rep = filt.process(rec, markers)
        trajs.append(traj)
        reports.append(rep)
    return trajs, reports


def summarise(name: str, reports: list[dict], seconds: float) -> dict:
    s = {
        "name": name,
        "frames_total": int(sum(r["frames_total"] for r in reports)),
        "frames_filled": int(sum(r["frames_filled"] for r in reports)),
        "frames_rejected": int(sum(r["frames_rejected"] for r in reports)),
        "seconds": float(seconds),
    }
    pe, re = _pooled_rms(reports, "pos_err_mm_rms"), _pooled_rms(reports, "rot_err_deg_rms")
    if pe is not None:
        s["pos_err_mm_rms"] = pe
        s["rot_err_deg_rms"] = re
        de = _pooled_rms(reports, "d_err_mm_rms")
        if de is not None:
            s["d_err_mm_rms"] = de
    s["markers_rejected"] = int(sum(r["markers_rejected"] for r in reports))
    s["frames_swapped_fixed"] = int(sum(r["frames_swapped_fixed"] for r in reports))
    s["coordinates_set_missing"] = int(sum(r.get("coordinates_set_missing", 0) for r in reports))
    s["timestamp_notes"] = [n for r in reports for n in r["notes"]]
    return s


def run_filter(ctx, inputs: dict) -> StageResult:
    recs: list[MarkerRecording] = inputs["demos"]["recordings"]
    markers = ctx.cfg.markers
    filt = registry.build("filter", ctx.cfg.filter)
    t0 = time.perf_counter()
    trajs, reports = filter_recordings(filt, recs, markers, ctx.progress)
    seconds = time.perf_counter() - t0
    summary = summarise(ctx.cfg.filter.name, reports, seconds)
    # the closed-form baseline beside it, whenever ground truth allows a comparison
    if "pos_err_mm_rms" in summary and ctx.cfg.filter.name != "kabsch":
        common = {k: v for k, v in ctx.cfg.filter.model_dump().items() if k in FilterParams.model_fields}
        tb = time.perf_counter()
        _, brep = filter_recordings(KabschFilter(FilterParams(**common)), recs, markers)
        b = summarise("kabsch", brep, time.perf_counter() - tb)
        summary["baseline"] = {k: b[k] for k in ("name", "pos_err_mm_rms", "rot_err_deg_rms", "seconds") if k in b}
    # a plugin filter whose parameters are not FilterParams: the built-ins' default check
    f = ctx.cfg.filter
    units = f.units_check if isinstance(f, FilterParams) else FilterParams.model_fields["units_check"].default
    frames = [task_frames(rec, tr, markers, units) for rec, tr in zip(recs, trajs)]
    summary["task_frames"] = frames_summary(frames)
    summary["trials"] = reports
    summary = _plain(summary)
    figures = []
    if not ctx.cfg.filter.figures:
        return StageResult(artefacts={"trajectories": trajs, "task_frames": frames}, summary=summary, figures=figures)
    for tr, rec in zip(trajs, recs):
        p = plots.plot_pose(tr, ctx.figure_path(f"filter_pose_{_safe(tr.trial)}.png"), rec.truth)
        figures.append(str(p.relative_to(ctx.run_dir)))
    figures.append(str(plots.plot_residuals(trajs, ctx.figure_path("filter_residuals.png")).relative_to(ctx.run_dir)))
    figures.append(str(plots.plot_gaps(trajs, ctx.figure_path("filter_gaps.png")).relative_to(ctx.run_dir)))
    return StageResult(artefacts={"trajectories": trajs, "task_frames": frames}, summary=summary, figures=figures)


def _plain(o):
    """JSON-safe plain python: NaN/inf -> None, numpy scalars -> python."""
    if isinstance(o, dict):
        return {str(k): _plain(v) for k, v in o.items()}
    if isinstance(o, (list, tuple)):
        return [_plain(v) for v in o]
    if isinstance(o, np.generic):
        o = o.item()
    if isinstance(o, float) and not np.isfinite(o):
        return None
    return o


def _safe(name: str) -> str:
    return "".join(c if c.isalnum() or c in "-_." else "_" for c in name)


SPEC = StageSpec("filter", ("filter", "markers"), ("demos",), run_filter)
