"""Figures of an online adaptation (kind ``adaptation``): the correction path in the receptacle's plane,
and one trial's wrench with and without the adaptation.

* :func:`plot_correction_path`: every trial's correction [dx, dy] of the tool in {R} over the trial (the
  runner's log ``adapt_offset``), from the origin (no correction) to where it ended, coloured by
  outcome, with the policy's events marked where the correction was when they happened; the square
  is the hole's clearance (a box within it drops in without touching a wall);
* :func:`plot_wrench_pair`: the sensed wrench of the same trial (same
  seeds: same robot, same box displacement) in two runs, say ``adaptation=none`` and a policy, over the
  demonstrations' mean +- 2 sigma, with the policy's events as vertical lines.

``python -m lfd.studies.adaptation_plots RUN_A RUN_B`` draws the pair from two finished run folders.
"""

from __future__ import annotations

import numpy as np

from lfd.plotting import CYCLE, FAILURE, GREY, SUCCESS, TRUTH, legend_below, pyplot, save_figure

MARKERS = ("^", "s", "D", "v", "P", "*", "h")
WRENCH_NAMES = ("$F_x$ [N]", "$F_y$ [N]", "$F_z$ [N]", "$M_x$ [N m]", "$M_y$ [N m]", "$M_z$ [N m]")


def _event_styles(events_per_trial) -> dict[str, tuple[str, str]]:
    names = list(dict.fromkeys(e.get("event", "?") for ev in events_per_trial for e in ev or []))
    return {n: (MARKERS[i % len(MARKERS)], CYCLE[(i + 1) % len(CYCLE)]) for i, n in enumerate(names)}


def plot_correction_path(
    path, adapt_t, adapt_offset, success, events_per_trial=None, clearance_mm: float | None = None, title: str = ""
) -> str:
    """adapt_t (M,), adapt_offset (N, M, 6) in {R} (m, rad), success (N,), events_per_trial: N lists of
    the policy's event dicts (``t``, ``event``); see the module doc."""
    from matplotlib.lines import Line2D

    plt = pyplot()
    t = np.asarray(adapt_t, float)
    off = np.asarray(adapt_offset, float) * 1e3
    success = np.asarray(success, bool)
    events_per_trial = events_per_trial or [[] for _ in range(len(off))]
    styles = _event_styles(events_per_trial)
    fig, ax = plt.subplots(figsize=(6.4, 6.0), layout="constrained")
    if clearance_mm:
        c = clearance_mm
        ax.plot([-c, c, c, -c, -c], [-c, -c, c, c, -c], color=GREY, ls=":", lw=1.0)
    for i in range(len(off)):
        ok = bool(success[i])
        col, ls = (SUCCESS, "-") if ok else (FAILURE, "--")
        ax.plot(off[i, :, 0], off[i, :, 1], color=col, ls=ls, lw=0.9, alpha=0.8)
        ax.plot(
            off[i, -1, 0], off[i, -1, 1], ls="", marker="o" if ok else "X", color=col, ms=5, zorder=4
        )  # over events
        for e in events_per_trial[i] or []:
            k = int(np.clip(np.searchsorted(t, float(e.get("t", t[0])), side="right") - 1, 0, len(t) - 1))
            mk, ec = styles[e.get("event", "?")]
            ax.plot(off[i, k, 0], off[i, k, 1], ls="", marker=mk, color=ec, ms=7, mec=TRUTH, mew=0.5)
    ax.plot(0, 0, ls="", marker="+", color=TRUTH, ms=10, mew=1.5)
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("correction dx in {R} [mm]")
    ax.set_ylabel("correction dy in {R} [mm]")
    handles = [
        Line2D([], [], color=SUCCESS, marker="o", label=f"seated ({success.sum()}): path, end"),
        Line2D([], [], color=FAILURE, ls="--", marker="X", label=f"not seated ({(~success).sum()})"),
        Line2D([], [], ls="", marker="+", color=TRUTH, label="no correction"),
    ]
    if clearance_mm:
        handles.append(Line2D([], [], color=GREY, ls=":", label=f"hole clearance ±{clearance_mm:g} mm"))
    handles += [Line2D([], [], ls="", marker=mk, color=ec, mec=TRUTH, label=name) for name, (mk, ec) in styles.items()]
    legend_below(fig, handles, ncol=3)
    ax.set_title(title or f"correction path in the receptacle's plane: {len(off)} trials")
    save_figure(fig, path)
    return str(path)


def plot_wrench_pair(
    path,
    t_a,
    W_a,
    t_b,
    W_b,
    label_a: str,
    label_b: str,
    t_demo=None,
    W_mean=None,
    W_cov=None,
    events=None,
    title: str = "",
) -> str:
    """The wrench (T, 6) of one trial in two runs (A solid, B dashed) over the demonstrations' band;
    ``events``: run A's policy events (vertical lines at their ``t``)."""
    from matplotlib.lines import Line2D

    plt = pyplot()
    fig, axs = plt.subplots(2, 3, figsize=(13, 6.4), sharex=True, layout="constrained")
    sd = None if W_cov is None else np.sqrt(np.clip(np.diagonal(np.asarray(W_cov, float), axis1=-2, axis2=-1), 0, None))
    styles = _event_styles([events or []])
    for i, ax in enumerate(axs.flat):
        if W_mean is not None:
            if sd is not None:
                ax.fill_between(
                    t_demo, W_mean[:, i] - 2 * sd[:, i], W_mean[:, i] + 2 * sd[:, i], color=GREY, alpha=0.2, lw=0
                )
            ax.plot(t_demo, W_mean[:, i], color=TRUTH, lw=1.0)
        ax.plot(t_b, W_b[:, i], color=CYCLE[1], lw=0.9, ls="--")
        ax.plot(t_a, W_a[:, i], color=CYCLE[0], lw=0.9)
        for e in events or []:
            ax.axvline(float(e["t"]), color=styles[e.get("event", "?")][1], lw=0.7, ls=":")
        ax.set_ylabel(WRENCH_NAMES[i])
    for ax in axs[1]:
        ax.set_xlabel("t [s] (the trial's clock)")
    handles = [Line2D([], [], color=CYCLE[0], label=label_a), Line2D([], [], color=CYCLE[1], ls="--", label=label_b)]
    if W_mean is not None:
        handles.append(Line2D([], [], color=TRUTH, label="demonstration mean ±2σ (band)"))
    handles += [Line2D([], [], color=c, ls=":", label=f"A: {n}") for n, (_, c) in styles.items()]
    legend_below(fig, handles, ncol=min(4, len(handles)))
    fig.suptitle(title or f"Wrench on {{R}}: {label_a} vs {label_b}")
    save_figure(fig, path)
    return str(path)
