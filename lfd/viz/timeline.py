"""The clip's clock as ``lfd-view`` samples it: the window [``--start``, ``--end``] that is shown, the
artefact times of the video frames (every ``speed / fps`` seconds of the artefact's clock) and the
recorded sample nearest to each time shown."""

from __future__ import annotations

import numpy as np

from lfd.viz.clips import ViewError


def nearest(t: np.ndarray, times: np.ndarray) -> np.ndarray:
    """Index of the sample of ``t`` (sorted) nearest to each of ``times``."""
    i = np.clip(np.searchsorted(t, times), 1, len(t) - 1) if len(t) > 1 else np.zeros(len(times), int)
    if len(t) > 1:
        i = np.where(np.abs(times - t[i - 1]) <= np.abs(t[i] - times), i - 1, i)
    return i.astype(int)


def window(t: np.ndarray, start: float | None, end: float | None) -> tuple[float, float]:
    t0 = float(t[0]) if start is None else max(float(start), float(t[0]))
    t1 = float(t[-1]) if end is None else min(float(end), float(t[-1]))
    if t1 < t0:
        given = " ".join(f"--{k} {v:g}" for k, v in (("start", start), ("end", end)) if v is not None)
        raise ViewError(f"{given}: nothing to show; the clip runs from {t[0]:.2f} s to {t[-1]:.2f} s")
    return t0, t1


MAX_FRAMES = 100_000  # frames one lfd-view call renders (an hour at 30 fps)


def frame_times(
    t: np.ndarray,
    fps: float,
    speed: float,
    start: float | None = None,
    end: float | None = None,
    max_frames: int | None = None,
) -> np.ndarray:
    """Artefact times of the video frames: every speed / fps seconds across [start, end]."""
    t0, t1 = window(t, start, end)
    n = float(np.floor((t1 - t0) * fps / speed + 1e-9)) + 1
    if max_frames is not None:
        n = min(n, max_frames)
    if not np.isfinite(n) or n > MAX_FRAMES:  # counted before anything is allocated
        raise ViewError(
            f"--fps {fps:g} --speed {speed:g}: {n:.3g} frames for {t1 - t0:.2f} s of the clip, more than "
            f"{MAX_FRAMES}; lower --fps, raise --speed or pass --max-frames"
        )
    return t0 + np.arange(int(n)) * speed / fps
