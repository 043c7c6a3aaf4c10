"""Figures of the regression, like the paper's: every dimension over time, the demonstrations thin,
the regressed mean with a +-2 sigma band, and (for a GMM) the components as 2-sigma ellipses in
each time-dimension projection. Rotations are shown as r = log(R_ref^T R) in degrees.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from matplotlib.patches import Polygon

from lfd.plotting import CYCLE, GREY, legend_below, pyplot, save_figure

MEAN = CYCLE[0]  # blue: the regressed mean and its band
COMPONENT = CYCLE[1]  # orange: GMM components, drawn as outlines so the band and demos stay visible

_DIMS = [
    ("p_x", 1e3, "mm"),
    ("p_y", 1e3, "mm"),
    ("p_z", 1e3, "mm"),
    ("r_x", np.rad2deg(1.0), "deg"),
    ("r_y", np.rad2deg(1.0), "deg"),
    ("r_z", np.rad2deg(1.0), "deg"),
    ("d", 1e3, "mm"),
]
_WRENCH = [("F_x", "N"), ("F_y", "N"), ("F_z", "N"), ("M_x", "N m"), ("M_y", "N m"), ("M_z", "N m")]


def _ellipse_xy(mean2, cov2, nsig=2.0, n=60):
    vals, vecs = np.linalg.eigh(cov2)
    a = np.linspace(0, 2 * np.pi, n)
    circ = np.stack([np.cos(a), np.sin(a)])
    return (vecs @ (nsig * np.sqrt(np.maximum(vals, 0))[:, None] * circ)).T + mean2


def plot_regression(path: str | Path, demos, t, mean, cov, mixture=None, title: str = "") -> Path:
    """demos: lfd.stats.dataset.Demos; mean (T, 7), cov (T, 7, 7) in the R_ref chart;
    mixture: lfd.stats.mixture.Mixture over xi = [t, p, r, d] (or None)."""
    plt = pyplot()
    fig, axes = plt.subplots(7, 1, figsize=(9, 13), sharex=True, layout="constrained")
    sd = np.sqrt(np.maximum(np.diagonal(cov, axis1=1, axis2=2), 0))
    for k, (ax, (lab, s, unit)) in enumerate(zip(axes, _DIMS)):
        for i, (td, yd) in enumerate(zip(demos.t, demos.y)):
            ax.plot(td, yd[:, k] * s, lw=0.6, color=GREY, alpha=0.9, label="demonstrations" if i == 0 else None)
        if mixture is not None:
            for j in range(mixture.n_components):
                m2 = mixture.means[j, [0, k + 1]] * [1, s]
                c2 = mixture.covariances[j][np.ix_([0, k + 1], [0, k + 1])] * np.outer([1, s], [1, s])
                ax.add_patch(
                    Polygon(
                        _ellipse_xy(m2, c2),
                        closed=True,
                        fill=False,
                        ec=COMPONENT,
                        alpha=0.8,
                        lw=0.7,
                        label="GMM components (2σ)" if j == 0 else None,
                    )
                )
        ax.fill_between(
            t,
            (mean[:, k] - 2 * sd[:, k]) * s,
            (mean[:, k] + 2 * sd[:, k]) * s,
            color=MEAN,
            alpha=0.22,
            lw=0,
            label="regressed mean ±2σ",
        )
        ax.plot(t, mean[:, k] * s, color=MEAN, lw=1.4, label="regressed mean")
        ax.set_ylabel(f"${lab}$ [{unit}]")
    legend_below(fig, ncol=4)
    axes[-1].set_xlabel("t [s]")
    fig.suptitle(title or r"regression in {R}: position p, rotation r = log($R_{ref}^T R$), finger distance d")
    save_figure(fig, path)
    return path


def plot_wrench(path: str | Path, t, resampled, w_mean, w_cov, title: str = "") -> Path:
    """resampled: (n, T, 6) trials on the query times; w_mean (T, 6), w_cov (T, 6, 6)."""
    plt = pyplot()

    fig, axes = plt.subplots(6, 1, figsize=(9, 11), sharex=True, layout="constrained")
    sd = np.sqrt(np.maximum(np.diagonal(w_cov, axis1=1, axis2=2), 0))
    for k, (ax, (lab, unit)) in enumerate(zip(axes, _WRENCH)):
        for i in range(len(resampled)):
            ax.plot(t, resampled[i, :, k], lw=0.5, color=GREY, label="demonstrations" if i == 0 else None)
        ax.fill_between(
            t, w_mean[:, k] - 2 * sd[:, k], w_mean[:, k] + 2 * sd[:, k], color=MEAN, alpha=0.22, lw=0, label="mean ±2σ"
        )
        ax.plot(t, w_mean[:, k], color=MEAN, lw=1.2, label="mean")
        ax.set_ylabel(f"${lab}$ [{unit}]")
    legend_below(fig, ncol=3)
    axes[-1].set_xlabel("t [s]")
    fig.suptitle(title or "demonstration wrench on {R}")
    save_figure(fig, path)
    return path
