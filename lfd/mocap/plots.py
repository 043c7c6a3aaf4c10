"""Figures of the filter stage: pose per trial, residuals, gaps (matplotlib, Agg)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from matplotlib.lines import Line2D
from matplotlib.patches import Patch
from matplotlib.ticker import MaxNLocator

from lfd.geometry import karcher_mean_so3, rotvec_relative
from lfd.mocap.gaps import runs
from lfd.plotting import CYCLE, FILLED, GREY, INVALID, legend_below, pyplot, save_figure
from lfd.types import PoseTrajectory

FITTED = CYCLE[2]  # bluish green: frames fitted from markers


def _shade(ax, t, mask, color):
    for a, b in runs(mask):
        ax.axvspan(t[a], t[min(b, len(t) - 1)], color=color, alpha=0.2, lw=0)


def plot_pose(traj: PoseTrajectory, path: Path, truth: dict | None = None) -> Path:
    plt = pyplot()
    t = traj.t
    fig, axs = plt.subplots(3, 1, figsize=(9, 7.5), sharex=True, layout="constrained")
    R0 = karcher_mean_so3(traj.R_R_G[traj.valid] if traj.valid.any() else traj.R_R_G)
    r = np.degrees(rotvec_relative(R0, traj.R_R_G))
    has_truth = bool(truth and "T_R_G" in truth and len(truth["T_R_G"]) == len(t))
    if has_truth:  # truth first, wide and pale, so the thin estimate on top leaves it visible
        T = np.asarray(truth["T_R_G"])
        axs[0].plot(t, T[:, :3, 3] * 1e3, color=GREY, lw=3.2, alpha=0.45, solid_capstyle="butt")
        axs[1].plot(t, np.degrees(rotvec_relative(R0, T[:, :3, :3])), color=GREY, lw=3.2, alpha=0.45)
    for i in range(3):  # x, y, z
        axs[0].plot(t, traj.p_R_G[:, i] * 1e3, color=CYCLE[i], lw=1.0)
        axs[1].plot(t, r[:, i], color=CYCLE[i], lw=1.0)
    axs[2].plot(t, traj.d_G * 1e3, color=CYCLE[4], lw=1.0)  # not an x/y/z colour: d is its own quantity
    for ax in axs:
        _shade(ax, t, traj.filled & traj.valid, FILLED)
        _shade(ax, t, ~traj.valid, INVALID)
    axs[0].set_ylabel("position $p$ [mm]")
    axs[1].set_ylabel("rotation from mean [deg]")
    axs[2].set_ylabel("finger distance $d$ [mm]")
    axs[2].set_xlabel("t [s]")
    handles = [Line2D([], [], color=CYCLE[i], lw=1.2, label=f"estimate, {c}") for i, c in enumerate("xyz")]
    if has_truth:
        handles.append(Line2D([], [], color=GREY, lw=3.2, alpha=0.45, label="ground truth"))
    handles += [Patch(color=FILLED, alpha=0.3, label="gap filled"), Patch(color=INVALID, alpha=0.3, label="invalid")]
    legend_below(fig, handles, ncol=len(handles))
    fig.suptitle(f"{traj.trial}: filtered gripper pose in {{R}}")
    save_figure(fig, path)
    return path


def plot_residuals(trajs: list[PoseTrajectory], path: Path) -> Path:
    """One row per trial (no traces on top of each other): fit residual and markers used."""
    plt = pyplot()
    n = max(len(trajs), 1)
    fig, axs = plt.subplots(n, 2, figsize=(10, 0.6 + 1.5 * n), sharex=True, squeeze=False, layout="constrained")
    top = max((int(np.max(tr.n_markers)) for tr in trajs if len(tr.n_markers)), default=1)
    for row, tr in zip(axs, trajs):
        row[0].plot(tr.t, tr.residual_rms * 1e3, lw=0.7, color=CYCLE[0])
        row[1].step(tr.t, tr.n_markers, where="post", lw=0.8, color=CYCLE[1])
        row[1].set_ylim(-0.3, top + 0.5)
        row[1].yaxis.set_major_locator(MaxNLocator(integer=True))
        row[0].set_ylabel(tr.trial, rotation=0, ha="right", va="center")
    axs[0, 0].set_title("marker residual RMS [mm]")
    axs[0, 1].set_title("gripper markers used [count]")
    for ax in axs[-1]:
        ax.set_xlabel("t [s]")
    fig.suptitle("pose-fit residuals per trial")
    save_figure(fig, path)
    return path


def plot_gaps(trajs: list[PoseTrajectory], path: Path) -> Path:
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(9, 1.4 + 0.4 * max(len(trajs), 1)), layout="constrained")
    kinds = (("fitted from markers", FITTED), ("gap filled", FILLED), ("invalid", INVALID))
    for i, tr in enumerate(trajs):
        masks = (~tr.filled & tr.valid, tr.filled & tr.valid, ~tr.valid)
        for mask, (_, color) in zip(masks, kinds):
            for a, b in runs(mask):
                ax.broken_barh([(tr.t[a], tr.t[min(b, len(tr.t) - 1)] - tr.t[a] + 1e-3)], (i - 0.4, 0.8), color=color)
    ax.set_yticks(range(len(trajs)), [tr.trial for tr in trajs])
    ax.set_ylim(-0.6, len(trajs) - 0.4)
    ax.invert_yaxis()
    ax.grid(False)
    ax.set_xlabel("t [s]")
    ax.set_title("frames per trial: fitted, gap filled, invalid")
    legend_below(fig, [Patch(color=c, label=lab) for lab, c in kinds], ncol=3)
    save_figure(fig, path)
    return path
