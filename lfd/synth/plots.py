"""Pictures of the synthetic world: the rendered scene and one trial's markers, finger distance and wrench."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from lfd.plotting import CYCLE, TRUTH, pyplot, save_figure
from lfd.types import MarkerRecording
from lfd.world.markers import Layout


def plot_trial(rec: MarkerRecording, layout: Layout, path: Path) -> Path:
    """Markers (gripper + fingers, with their occlusion gaps), finger distance and wrench of one trial."""
    plt = pyplot()

    t, wt = rec.t, rec.wrench_t
    fig, ax = plt.subplots(
        4, 1, figsize=(11, 10), sharex=True, gridspec_kw={"height_ratios": [1.3, 0.8, 1, 1]}, layout="constrained"
    )

    def legend_right(a, **kw):  # beside the axes, never over the traces
        a.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0.0, **kw)

    names = rec.truth.get("phase_names")
    if names is not None:
        t0, t1 = rec.truth["phase_t0"], rec.truth["phase_t1"]
        for a in ax:
            for k, (s, e) in enumerate(zip(t0, t1)):
                if k % 2:
                    a.axvspan(s, e, color="0.93", lw=0, zorder=0)
        for s, e, n in zip(t0, t1, names):
            ax[0].text(
                (s + e) / 2,
                1.01,
                str(n),
                transform=ax[0].get_xaxis_transform(),
                ha="center",
                va="bottom",
                fontsize=7,
                rotation=30,
            )
    for k, name in enumerate([*layout.gripper, *layout.fingers]):
        i = rec.labels.index(name)
        ax[0].plot(t, rec.markers[:, i, 2] * 1000, lw=0.8, label=name, color=CYCLE[k % len(CYCLE)])
    ax[0].set_ylabel("marker z in {W} [mm]")
    legend_right(ax[0], title="marker")
    i1, i2 = rec.labels.index(layout.fingers[0]), rec.labels.index(layout.fingers[1])
    d = np.linalg.norm(rec.markers[:, i1] - rec.markers[:, i2], axis=-1) - layout.finger_marker_offset
    ax[1].plot(t, d * 1000, lw=1, label="from finger\nmarkers", color=CYCLE[0])
    if "d_G" in rec.truth:
        ax[1].plot(t, rec.truth["d_G"] * 1000, "--", color=TRUTH, lw=0.8, label="ground truth")
    ax[1].set_ylabel("finger distance [mm]")
    legend_right(ax[1])
    if rec.wrench is not None:
        for k, n in enumerate(("F_x", "F_y", "F_z")):
            ax[2].plot(wt, rec.wrench[:, k], lw=0.6, label=f"${n}$", color=CYCLE[k])
        for k, n in enumerate(("M_x", "M_y", "M_z")):
            ax[3].plot(wt, rec.wrench[:, 3 + k], lw=0.6, label=f"${n}$", color=CYCLE[k])
        legend_right(ax[2])
        legend_right(ax[3])
    ax[2].set_ylabel("force on {R} [N]")
    ax[3].set_ylabel("torque on {R} [N m]")
    ax[3].set_xlabel("t [s]")
    ax[3].set_xlim(t[0], t[-1])
    fig.suptitle(
        f"synthetic demonstration {rec.trial}: markers, finger distance, wrench at the receptacle\n"
        "(shaded: alternate task phases)"
    )
    save_figure(fig, path)
    return Path(path)
