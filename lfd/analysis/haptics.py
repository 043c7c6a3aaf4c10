"""Replay metrics: success-rate interval and the haptic mismatch between demonstration and replay.

Wrenches are [Fx Fy Fz Mx My Mz] applied *on* {R}, expressed in {R} (N, N*m), the convention of
Reference.wrench_mean and Replay.wrench. Both come out of the same measurement chain before they
meet here: the F/T sensor model of ``lfd.world.ft_sensor`` (anti-aliasing filter, 1 kHz, bias,
drift, noise, quantisation), the tare over the first ``ft_sensor.tare_s``, and the box average
(``ft_sensor.box_average``) onto a 100 Hz clock (the reference's query times for the
demonstrations, the log clock for the replay); :func:`haptic_mismatch` then only interpolates the
replay's filtered signal onto the reference's times.
"""

from __future__ import annotations

import numpy as np

from lfd.plotting import FAILURE, OKABE_ITO, SUCCESS, TRUTH, legend_below, pyplot, save_figure

BAND = OKABE_ITO["yellow"]  # the demonstrations' ±2σ: a colour no replay line has
BAND_ALPHA = 0.45  # visible through, and over, thirty replay lines

AXES = ("x", "y", "z")


def wilson_interval(k: int, n: int, z: float = 1.959963984540054) -> tuple[float, float]:
    """Wilson score interval for a binomial proportion k/n (95% by default; ``z``: the normal quantile of
    the level): ``scipy.stats.binomtest(k, n).proportion_ci(method="wilson")``; n <= 0 gives (0, 1)."""
    if n <= 0:
        return (0.0, 1.0)
    if not 0 <= k <= n:
        raise ValueError(f"wilson_interval: successes k={k} must lie in [0, n={n}]")
    from scipy import stats  # scipy.stats costs ~0.6 s to import; commands that only compose a config never call this

    ci = stats.binomtest(int(k), int(n)).proportion_ci(confidence_level=2 * stats.norm.cdf(z) - 1, method="wilson")
    return (float(ci.low), float(ci.high))


def resample(t_src: np.ndarray, x: np.ndarray, t_dst: np.ndarray) -> np.ndarray:
    """Linear interpolation of x (..., T_src, C) from t_src onto t_dst, held at the ends."""
    x = np.asarray(x, float)
    idx = np.clip(np.searchsorted(t_src, t_dst, side="right") - 1, 0, len(t_src) - 2)
    t0, t1 = t_src[idx], t_src[idx + 1]
    s = np.clip((t_dst - t0) / np.where(t1 > t0, t1 - t0, 1.0), 0.0, 1.0)[:, None]
    return x[..., idx, :] * (1 - s) + x[..., idx + 1, :] * s


def wrench_rmse(W: np.ndarray, W_ref: np.ndarray) -> np.ndarray:
    """Per-axis RMSE (N, 6) of replays W (N, T, 6) against the reference W_ref (T, 6), NaN-safe."""
    d = np.asarray(W, float) - np.asarray(W_ref, float)[None]
    return np.sqrt(np.nanmean(d**2, axis=1))


def auc(scores: np.ndarray, positive: np.ndarray) -> float:
    """Area under the ROC curve of ``scores`` for the ``positive`` class (Mann-Whitney U / n1 n0).

    0.5 = no separation, 1 = every positive scores above every negative. NaN if a class is empty.
    """
    s = np.asarray(scores, float)
    pos = np.asarray(positive, bool)
    n1, n0 = int(pos.sum()), int((~pos).sum())
    if n1 == 0 or n0 == 0:
        return float("nan")
    diff = s[pos][:, None] - s[~pos][None, :]
    return float(((diff > 0).sum() + 0.5 * (diff == 0).sum()) / (n1 * n0))


def haptic_mismatch(t_demo, W_demo, t_rep, W_rep, success) -> dict:
    """Mismatch of each replay against the demonstration mean wrench, on the demonstration clock.

    Returns per-trial RMSE (N, 6), peak |Mz| (N,), per-axis mean RMSE over trials and
    ``auc_peak_tau_z``: the AUC of peak |Mz| for telling successes from failures (1 = every
    success twists {R} harder than every failure, 0 = the reverse, 0.5 = no separation).
    """
    W_rep_d = resample(np.asarray(t_rep, float), W_rep, np.asarray(t_demo, float))
    rmse = wrench_rmse(W_rep_d, W_demo)
    peak_tz = np.max(np.abs(np.asarray(W_rep)[..., 5]), axis=-1)
    mean_rmse = np.nanmean(rmse, axis=0)
    success = np.asarray(success, bool)
    return {
        "rmse": rmse,
        "peak_tau_z_Nm": peak_tz,
        "force_rmse_N": {a: float(mean_rmse[i]) for i, a in enumerate(AXES)},
        "torque_rmse_Nm": {a: float(mean_rmse[3 + i]) for i, a in enumerate(AXES)},
        "demo_peak_tau_z_Nm": float(np.max(np.abs(np.asarray(W_demo)[:, 5]))),
        "auc_peak_tau_z": auc(peak_tz, success),
    }


def plot_wrench_band(path, t_demo, W_mean, W_cov, t_rep, W_rep, success, title: str = "") -> str:
    """The paper's figure: demonstration mean +- 2 sigma against every replay, coloured by outcome
    (seated: blue, solid; not seated: vermillion, dashed)."""
    save_figure(wrench_band_figure(t_demo, W_mean, W_cov, t_rep, W_rep, success, title), path)
    return str(path)


def wrench_band_figure(t_demo, W_mean, W_cov, t_rep, W_rep, success, title: str = ""):
    """The figure of ``plot_wrench_band``. The band is drawn over the replays (a light fill with dotted
    edges), so many replay lines cannot hide it; the mean is drawn on top of everything."""
    from matplotlib.lines import Line2D
    from matplotlib.patches import Patch

    plt = pyplot()

    names = ["$F_x$ [N]", "$F_y$ [N]", "$F_z$ [N]", "$M_x$ [N m]", "$M_y$ [N m]", "$M_z$ [N m]"]
    fig, axs = plt.subplots(2, 3, figsize=(13, 6.4), sharex=True, layout="constrained")
    sd = None if W_cov is None else np.sqrt(np.clip(np.diagonal(W_cov, axis1=-2, axis2=-1), 0, None))
    success = np.asarray(success, bool)
    for i, ax in enumerate(axs.flat):
        for n in range(len(W_rep)):
            ok = bool(success[n])
            ax.plot(
                t_rep,
                W_rep[n, :, i],
                lw=0.7,
                alpha=0.7,
                color=SUCCESS if ok else FAILURE,
                ls="-" if ok else "--",
                zorder=1,
            )
        if sd is not None:
            lo, hi = W_mean[:, i] - 2 * sd[:, i], W_mean[:, i] + 2 * sd[:, i]
            ax.fill_between(t_demo, lo, hi, color=BAND, alpha=BAND_ALPHA, lw=0, zorder=2)
            for edge in (lo, hi):
                ax.plot(t_demo, edge, color=TRUTH, lw=0.8, ls=":", zorder=3)
        ax.plot(t_demo, W_mean[:, i], color=TRUTH, lw=1.5, zorder=4)
        ax.set_ylabel(names[i])
    for ax in axs[1]:
        ax.set_xlabel("t [s]")
    legend_below(
        fig,
        [
            Line2D([], [], color=TRUTH, label="demonstration mean"),
            Patch(facecolor=BAND, alpha=BAND_ALPHA, edgecolor=TRUTH, ls=":", label="demonstration ±2σ"),
            Line2D([], [], color=SUCCESS, label=f"replay seated ({success.sum()})"),
            Line2D([], [], color=FAILURE, ls="--", label=f"replay not seated ({(~success).sum()})"),
        ],
        ncol=4,
    )
    fig.suptitle(title or "Wrench on {R}: demonstration vs replays")
    return fig
