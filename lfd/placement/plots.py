"""Placement figures: score heatmap with the task (the paper's Fig. 5a), q(t) against limits,
manipulability and tracking error over time."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from matplotlib.patches import Circle, Rectangle
from matplotlib.transforms import Affine2D

from lfd.plotting import CYCLE, GREY, LIMIT, OKABE_ITO, legend_below, pyplot, save_figure


def _plt():
    return pyplot()


def heatmap(
    path: Path, grid, shape, rounds, best, ref_p, task=None, keep_out_radius: float = 0.0, title: str = ""
) -> Path:
    """Scores over the grid (first yaw offset if several: the best over yaws per cell)."""
    return save_figure(heatmap_figure(grid, shape, rounds, best, ref_p, task, keep_out_radius, title), path)


def heatmap_figure(grid, shape, rounds, best, ref_p, task=None, keep_out_radius: float = 0.0, title: str = ""):
    plt = _plt()
    n_yaw, ny, nx = shape
    S = np.asarray(grid.score).reshape(n_yaw, ny, nx)
    with np.errstate(all="ignore"):
        Sbest = np.where(np.isnan(S).all(0), np.nan, np.nanmax(np.where(np.isnan(S), -np.inf, S), 0))
    B = np.asarray(grid.bases).reshape(n_yaw, ny, nx, 3)
    xs, ys = B[0, 0, :, 0], B[0, :, 0, 1]
    reasons = np.asarray(grid.reason).reshape(n_yaw, ny, nx)
    fig, ax = plt.subplots(figsize=(6.6, 6.6))
    dx = (xs[1] - xs[0]) if nx > 1 else 0.2
    dy = (ys[1] - ys[0]) if ny > 1 else 0.2
    ext = [xs[0] - dx / 2, xs[-1] + dx / 2, ys[0] - dy / 2, ys[-1] + dy / 2]
    im = ax.imshow(np.ma.masked_invalid(Sbest), origin="lower", extent=ext, cmap="viridis", aspect="equal")
    fig.colorbar(im, ax=ax, shrink=0.75, label=r"time-averaged manipulability $\sqrt{\det J J^T}$")
    marks = {
        "keep_out": ("x", OKABE_ITO["vermillion"], "keep-out"),
        "tracking": (".", GREY, "tracking error / unreachable"),
        "limits": ("s", OKABE_ITO["orange"], "joint limit hit"),
    }
    for r, (mk, col, lab) in marks.items():
        m = (reasons == r).all(0) if n_yaw > 1 else reasons[0] == r
        if m.any():
            ax.scatter(
                B[0][..., 0][m],
                B[0][..., 1][m],
                marker=mk,
                color=col,
                s=18,
                label=lab,
                facecolors="none" if mk == "s" else None,
            )
    if rounds:
        R = np.concatenate([r.bases for r in rounds])
        ax.scatter(R[:, 0], R[:, 1], s=5, color=OKABE_ITO["reddish_purple"], alpha=0.7, label="CMA-ES candidates")
    ax.plot(ref_p[:, 0], ref_p[:, 1], color=OKABE_ITO["sky_blue"], lw=1.5, label="reference path (x, y)")
    if task is not None:
        outer = 2 * task.outer_half
        ax.add_patch(
            Rectangle(
                (-outer / 2, -outer / 2), outer, outer, fill=False, ec="k", lw=1.5, label=f"{task.fixed_name} {{R}}"
            )
        )
        bx, by, byaw = task.part_start
        rect = Rectangle(
            (bx - task.part_width / 2, by - task.part_width / 2),
            task.part_width,
            task.part_width,
            fill=False,
            ec=OKABE_ITO["orange"],
            lw=1.5,
            label=f"{task.held_name} start",
        )
        rect.set_transform(Affine2D().rotate_around(bx, by, byaw) + ax.transData)
        ax.add_patch(rect)
    if keep_out_radius > 0:
        ax.add_patch(Circle((0, 0), keep_out_radius, fill=False, ls="--", ec=OKABE_ITO["vermillion"], lw=0.8))
    if best is not None and np.all(np.isfinite(best)):
        ax.plot(best[0], best[1], marker="*", ms=16, color=OKABE_ITO["vermillion"], mec="k", label="chosen base")
        L = 0.15  # the base's heading: where its x axis points (the yaw the optimiser chose)
        ax.annotate(
            "",
            xy=(best[0] + L * np.cos(best[2]), best[1] + L * np.sin(best[2])),
            xytext=(best[0], best[1]),
            arrowprops=dict(arrowstyle="->", color=OKABE_ITO["vermillion"], lw=1.5),
        )
        ax.plot(
            [],
            [],
            ls="none",
            marker=r"$\rightarrow$",
            ms=14,
            color=OKABE_ITO["vermillion"],
            label=f"base heading: its x axis, yaw {np.rad2deg(best[2]):+.0f}°",
        )
    ax.set_xlim(ext[0], ext[1])
    ax.set_ylim(ext[2], ext[3])
    ax.set_xlabel("base x in {R} [m]")
    ax.set_ylabel("base y in {R} [m]")
    ax.set_title(title or "base placement: time-averaged manipulability")
    ax.grid(False)
    ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.12), ncol=3, fontsize=7, framealpha=0.9)
    return fig


def joints(path: Path, t, q, lo, hi, qd=None, qd_max=None, continuous=None) -> Path:
    return save_figure(joints_figure(t, q, lo, hi, qd, qd_max, continuous), path)


def joints_figure(t, q, lo, hi, qd=None, qd_max=None, continuous=None):
    """q(t) (and dq/dt) per joint against its limits (dashed). A continuous joint (``continuous[i]``)
    has no position limit: its panel is scaled to the motion and says "continuous", not ±2 pi lines."""
    plt = _plt()
    n = q.shape[1]
    continuous = np.zeros(n, bool) if continuous is None else np.asarray(continuous, bool)
    fig, axs = plt.subplots(n, 2 if qd is not None else 1, figsize=(9, 1.3 * n), sharex=True, squeeze=False)
    for i in range(n):
        ax = axs[i, 0]
        ax.plot(t, q[:, i], lw=1, color=CYCLE[0])
        if continuous[i]:
            lo_i, hi_i = float(np.min(q[:, i])), float(np.max(q[:, i]))
            pad = max(0.1 * (hi_i - lo_i), 0.05)
            ax.set_ylim(lo_i - pad, hi_i + pad)
            ax.text(
                0.99, 0.92, "continuous: no limit", transform=ax.transAxes, ha="right", va="top", fontsize=6, color=GREY
            )
        else:
            for v in (lo[i], hi[i]):
                ax.axhline(v, color=LIMIT, ls="--", lw=0.8)
            span = max(hi[i] - lo[i], 1e-9)
            ax.set_ylim(lo[i] - 0.05 * span, hi[i] + 0.05 * span)
        ax.set_ylabel(f"q{i + 1} [rad]", fontsize=7)
        if qd is not None:
            ax = axs[i, 1]
            ax.plot(t, qd[:, i], lw=1, color=CYCLE[2])
            for v in (-qd_max[i], qd_max[i]):
                ax.axhline(v, color=LIMIT, ls="--", lw=0.8)
            ax.set_ylabel(f"dq{i + 1} [rad/s]", fontsize=7)
    axs[-1, 0].set_xlabel("t [s]")
    if qd is not None:
        axs[-1, 1].set_xlabel("t [s]")
    axs[0, 0].set_title("joint angle q")
    if qd is not None:
        axs[0, 1].set_title("joint velocity dq/dt")
    fig.suptitle("joint solution at the chosen base against the limits (dashed; continuous joints have none)")
    return fig


def manipulability(path: Path, t, w, w_none=None, label: str = "with cost") -> Path:
    plt = _plt()
    fig, ax = plt.subplots(figsize=(7, 3.4), layout="constrained")
    ax.plot(t, w, color=CYCLE[0], label=f"{label} (mean {np.mean(w):.4f})")
    if w_none is not None:
        ax.plot(t, w_none, color=CYCLE[1], label=f"cost = none (mean {np.mean(w_none):.4f})", ls="--")
    ax.set_xlabel("t [s]")
    ax.set_ylabel(r"manipulability $\sqrt{\det J J^T}$")
    ax.set_title("manipulability along the task at the chosen base")
    legend_below(fig, ncol=2)
    save_figure(fig, path)
    return path


def tracking(path: Path, t, err_pos, err_rot, pos_max_mm: float = 1.0, rot_max_deg: float = 0.5) -> Path:
    """Position [mm] and rotation [deg] error, each on its own log axis with its feasibility bound
    (``err_pos_max_mm`` / ``err_rot_max_deg`` of the base optimiser)."""
    plt = _plt()
    fig, axs = plt.subplots(2, 1, figsize=(7, 4.6), sharex=True, layout="constrained")
    for ax, err, lim, name, unit, col in (
        (axs[0], np.asarray(err_pos) * 1e3, pos_max_mm, "position error", "mm", CYCLE[0]),
        (axs[1], np.degrees(err_rot), rot_max_deg, "rotation error", "deg", CYCLE[2]),
    ):
        ax.semilogy(t, np.maximum(err, 1e-9), color=col, lw=1.2, label=f"{name} (max {np.max(err):.2g} {unit})")
        ax.axhline(lim, color=LIMIT, ls=":", lw=1.0, label=f"feasibility bound {lim:g} {unit}")
        ax.set_ylabel(f"{name} [{unit}]")
        ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0.0)
    axs[1].set_xlabel("t [s]")
    fig.suptitle("tracking error of the joint solution at the chosen base")
    save_figure(fig, path)
    return path
