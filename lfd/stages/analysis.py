"""The analysis stage: the final table, the replay's outcome statistics and the report of
everything that ran before it.

When a replay ran, the summary section ``analysis`` carries (see docs/analysis.md): ``per_trial``
(the table every statistic is made of, ``lfd.analysis.outcomes``), ``outcomes`` (success vs
displacement, the attribution, the final box position, the tau_z and landing signatures with
bootstrap CIs), ``phase_aligned`` (demonstration vs replay wrench per task phase, on the clock and
after DTW), ``seating_bias`` (the reference at the seating moment against the true receptacle),
``demo_signatures`` and ``notes`` (what could not be computed, and why).
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from lfd.analysis.alignment import phase_aligned_comparison
from lfd.analysis.outcomes import outcome_statistics, to_table
from lfd.analysis.phases import demo_phases, span
from lfd.analysis.report import write_report
from lfd.analysis.seating import carry_index, in_hand_offsets, seating_bias
from lfd.analysis.signatures import demo_signatures, signature_columns, twist_window
from lfd.geometry import quat_to_matrix
from lfd.sim.displacement import demonstrated_spread, displacement_sigma, sweep_axes
from lfd.sim.tool_pose import tool_poses_R
from lfd.stage import StageResult, StageSpec
from lfd.stages.replay_plan import prepare_plan
from lfd.summary_table import format_table


def _artefact(inputs: dict, stage: str, name: str):
    """Artefact ``name`` of ``stage`` when that stage ran in this run (or was reused by it), else None."""
    return (inputs.get(stage) or {}).get(name)


def _pose(x: np.ndarray) -> np.ndarray:
    """(N, 7) [x y z qw qx qy qz] -> (N, 4, 4)."""
    T = np.tile(np.eye(4), (len(x), 1, 1))
    T[:, :3, :3] = quat_to_matrix(x[:, 3:], "wxyz")
    T[:, :3, 3] = x[:, :3]
    return T


def in_hand(ctx, inputs, rep, T_G_B_demo) -> dict | None:
    """The box's offset in the robot's hand at the carry moment of each trial (NaN: never lifted), with
    the tool pose from the replay's own model of the simulated robot (its true base and errors)."""
    cal = _artefact(inputs, "calibration", "calibration")
    pl = _artefact(inputs, "placement", "placement")
    if cal is None or pl is None:
        return None
    # only the simulated robot is needed, not the trajectory (retargeting all of it takes seconds)
    short = replace(pl, t=pl.t[:2], q=pl.q[:2], qd=pl.qd[:2], d=pl.d[:2])
    plan, _ = prepare_plan(ctx.cfg, short, cal)  # not run: no worker discovers plugins
    k = carry_index(rep.box_pose[..., 2])
    rows = np.arange(len(k))
    kk = np.maximum(k, 0)
    period = float(np.degrees(ctx.cfg.task.yaw_period))
    off = in_hand_offsets(tool_poses_R(plan, rep.q[rows, kk]), _pose(rep.box_pose[rows, kk]), T_G_B_demo, period)
    return {key: np.where(k >= 0, v, np.nan) for key, v in off.items()}


def replay_outcomes(ctx, inputs) -> dict | None:
    """The replay's outcome statistics (the module doc), or None when no replay ran."""
    rep = _artefact(inputs, "replay", "replay")
    if rep is None:
        return None
    cfg = ctx.cfg
    notes = []
    recs = _artefact(inputs, "demos", "recordings") or []
    ref = _artefact(inputs, "regressor", "reference")
    align = cfg.regressor.align
    phases = demo_phases(recs, align)
    if phases is None:
        notes.append("the demonstrations carry no phase boundaries (recorded data): no phase windows")
    elif "twist" not in phases:
        notes.append("the demonstrations have no twist phase: the tau_z window is the seated hold (settle to open)")
    if align == "dtw" and phases is not None:
        notes.append("regressor.align=dtw: the phase windows are the demonstrations' mean boundaries, not warped")
    bias = seating_bias(recs, ref, float(np.degrees(cfg.task.yaw_period)))
    if bias is None:
        notes.append("no ground truth in the demonstrations: no seating bias")
    n = len(rep.success)
    disp = np.asarray(rep.displacement, float)
    dcfg = cfg.replay.displacement
    cols = {
        "success": np.asarray(rep.success, bool).tolist(),
        "dx_mm": disp[:, 0] * 1e3,
        "dy_mm": disp[:, 1] * 1e3,
        "dyaw_deg": np.rad2deg(disp[:, 2]),
        "axis": sweep_axes(dcfg, n) if dcfg.distribution == "sweep" else [None] * n,
        "final_x_mm": rep.box_pose[:, -1, 0] * 1e3,
        "final_y_mm": rep.box_pose[:, -1, 1] * 1e3,
    }
    sit = cfg.replay.situations
    moved = sit.enabled and (sit.fixed_mm > 0 or sit.fixed_yaw_deg > 0)
    perceived = cfg.replay.perception == "mocap"  # each trial re-planned for the box it saw
    hand = (
        None
        if moved or perceived
        else in_hand(ctx, inputs, rep, None if bias is None else np.asarray(bias["in_hand_T_G_B"]))
    )
    if moved:  # each trial's base moved relative to {R}: replay.situations has each trial's own in-hand offset
        notes.append("replay.situations moved the fixed part: no in-hand offsets here (replay.situations.trials)")
    elif perceived:
        notes.append(
            "replay.perception=mocap re-plans each trial: no in-hand offsets against the nominal plan here "
            "(replay.situations.trials)"
        )
    elif hand is None:
        notes.append("no calibration/placement artefacts: no in-hand offsets")
    else:
        cols.update(hand_x_mm=hand["x_mm"], hand_y_mm=hand["y_mm"], hand_yaw_deg=hand["yaw_deg"])
    cols.update(signature_columns(rep.t, rep.wrench, rep.box_pose, phases))
    table = to_table(cols)
    mm, deg = displacement_sigma(
        dcfg, demonstrated_spread(cfg.demos, cfg.task) if dcfg.distribution == "demonstrated" else None
    )
    scales = {"dx_mm": mm, "dy_mm": mm, "dyaw_deg": deg}
    roles = cfg.task.phases  # the task's analysis windows, as (first, last) demonstration phase
    windows = {
        "twist": span(phases, *roles["seated_hold"]) or twist_window(phases),
        "twist_in_demos": bool(phases and "twist" in phases),
        "landing": span(phases, *roles["landing"]) or span(phases, "insert"),
    }
    wm = None if ref is None else ref.wrench_mean
    return {
        "per_trial": table,
        "scales": scales,
        "windows": windows,
        "outcomes": outcome_statistics(table, scales, windows),
        "phase_aligned": phase_aligned_comparison(None if ref is None else ref.t, wm, rep.t, rep.wrench, phases),
        "seating_bias": bias,
        "demo_signatures": None if ref is None else demo_signatures(ref.t, wm, phases),
        "demo_phases": phases,
        "notes": notes,
    }


def run_analysis(ctx, inputs) -> StageResult:
    figures = [f for f in ctx.figures if (ctx.run_dir / f).exists()]  # published by the runner
    section = replay_outcomes(ctx, inputs) or {}
    written = []
    if ctx.cfg.analysis.report:
        cfg = ctx.cfg.model_dump(mode="json")
        parts = (ctx.cfg.task.held_name, ctx.cfg.task.fixed_name)
        written = write_report(
            ctx.run_dir, {**ctx.summary, "analysis": section}, cfg, figures, ctx.cfg.analysis.formats, parts
        )
    return StageResult(
        {},
        {
            **section,
            "table": format_table({**ctx.summary, "analysis": section}).splitlines(),
            "report": [p.name for p in written],
            "figures": figures,
        },
    )


# The artefacts of whatever ran before it, none required. Its statistics read the sections below (the
# replay's simulated robot is rebuilt for the in-hand offsets); the report embeds the whole config,
# which is why it is never cached.
SPEC = StageSpec(
    "analysis",
    (
        "analysis",
        "regressor",
        "replay",
        "robot",
        "robot_error",
        "task",
        "controller",
        "ft_sensor",
        "adaptation",
        "demos",
    ),
    (),
    run_analysis,
    cache=False,
    uses=("demos", "regressor", "placement", "calibration", "replay"),
)
