"""Figures of the replay: where each trial's box started and whether it was seated."""

from __future__ import annotations

import numpy as np
from matplotlib.lines import Line2D

from lfd.plotting import FAILURE, SUCCESS, legend_below, pyplot, save_figure


def plot_displacement(path, disp, success) -> str:
    """disp (N, 3): the box start displacement [dx m, dy m, dyaw rad] of each trial; success (N,)."""
    plt = pyplot()
    disp = np.asarray(disp, float)
    success = np.asarray(success, bool)
    fig, axs = plt.subplots(1, 2, figsize=(10, 4.4), layout="constrained")
    # outcome by colour and by marker shape, so it survives grey-scale printing
    for mask, col, mk in ((success, SUCCESS, "o"), (~success, FAILURE, "X")):
        axs[0].scatter(disp[mask, 0] * 1e3, disp[mask, 1] * 1e3, color=col, marker=mk, s=36)
        axs[1].scatter(
            np.rad2deg(disp[mask, 2]), np.hypot(disp[mask, 0], disp[mask, 1]) * 1e3, color=col, marker=mk, s=36
        )
    axs[0].set_xlabel("dx in {R} [mm] (finger-opening axis at grasp yaw 0)")
    axs[0].set_ylabel("dy in {R} [mm]")
    axs[0].set_aspect("equal", adjustable="datalim")  # equal mm on both axes, without squashing the panel
    axs[0].set_title("box start offset in the plane")
    axs[1].set_xlabel("dyaw [deg]")
    axs[1].set_ylabel("|dp| [mm]")
    axs[1].set_title("yaw offset against distance")
    legend_below(
        fig,
        [
            Line2D([], [], ls="", marker="o", color=SUCCESS, label=f"seated ({success.sum()})"),
            Line2D([], [], ls="", marker="X", color=FAILURE, label=f"not seated ({(~success).sum()})"),
        ],
        ncol=2,
    )
    fig.suptitle(f"replay trials by box start displacement: {success.sum()} of {len(success)} seated")
    save_figure(fig, path)
    return str(path)
