"""Offscreen frames of one replay trial as a contact sheet (``replay.render_frames``; needs EGL or OSMesa)."""

from __future__ import annotations

import numpy as np

from lfd.plotting import pyplot, save_figure
from lfd.sim import pool
from lfd.sim.plan import ReplayPlan
from lfd.sim.pool import init_worker
from lfd.sim.trial import run_trial


def render_trial(
    plan: ReplayPlan,
    disp: np.ndarray,
    n_frames: int,
    path,
    camera: str = "overview",
    size: tuple[int, int] = (360, 480),
) -> str:
    """Re-run one trial in this process and save ``n_frames`` offscreen frames as one contact sheet."""
    import mujoco

    init_worker(plan)
    W = dict(pool._WORKER)
    m = W["m"]
    n = len(W["t_ctrl"])
    log_every = max(1, int(round(1.0 / (plan.replay.log_rate_hz * plan.replay.timestep))))
    every = max(log_every, (n // max(n_frames, 1)) // log_every * log_every)
    renderer = mujoco.Renderer(m, *size)
    frames, times = [], []

    def grab(d, k):
        if len(frames) < n_frames:
            renderer.update_scene(d, camera=camera)
            frames.append(renderer.render().copy())
            times.append(W["t_ctrl"][k])

    res = run_trial(0, np.asarray(disp, float), on_frame=grab, frame_every=every, **W)
    renderer.close()
    plt = pyplot()

    cols = min(4, len(frames))
    rows = (len(frames) + cols - 1) // cols
    fig, axs = plt.subplots(rows, cols, figsize=(3.2 * cols, 2.5 * rows), squeeze=False)
    for ax in axs.flat:
        ax.axis("off")
    for ax, img, t in zip(axs.flat, frames, times):
        ax.imshow(img)
        ax.set_title(f"t = {t:.1f} s", fontsize=8)
    fig.suptitle(f"replay trial 0 ({'seated' if res.success else 'not seated'})", fontsize=10)
    save_figure(fig, path, dpi=110)
    return str(path)
