"""``lfd-view`` with a display: the clip played in ``mujoco.viewer.launch_passive``, positions set from
the artefact at real time x ``--speed`` (kinematics only: ``mj_forward``), looping (``--once``: to the
end); space pauses, Tab and Shift+Tab show the viewer's panels.
"""

from __future__ import annotations

import threading
import time

import numpy as np

from lfd.viz.clips import Clip
from lfd.viz.timeline import nearest, window


def play(
    clip: Clip,
    *,
    speed: float = 1.0,
    start: float | None = None,
    end: float | None = None,
    loop: bool = True,
    camera: str | None = None,
    refresh_hz: float = 60.0,
    viewer=None,
) -> int:
    """Play the clip in ``mujoco.viewer.launch_passive`` until the window closes; returns frames shown.

    ``viewer``: the module providing ``launch_passive`` (tests pass a stand-in).
    """
    import mujoco

    if viewer is None:
        import mujoco.viewer as viewer
    t0, t1 = window(clip.t, start, end)
    m = clip.model
    d = mujoco.MjData(m)
    state = {"paused": False}

    def key(code: int) -> None:
        if code == 32:  # space
            state["paused"] = not state["paused"]

    shown = 0
    before = set(threading.enumerate())
    # the side panels (Tab / Shift+Tab bring them back) would cover most of a small window
    v = viewer.launch_passive(m, d, key_callback=key, show_left_ui=False, show_right_ui=False)
    ui_threads = [th for th in threading.enumerate() if th not in before]
    with v:
        with v.lock():
            if camera is not None:
                v.cam.type = mujoco.mjtCamera.mjCAMERA_FIXED
                v.cam.fixedcamid = m.camera(camera).id
            else:
                v.cam.type = mujoco.mjtCamera.mjCAMERA_FREE
                v.cam.lookat[:] = clip.camera["lookat"]
                v.cam.distance = clip.camera["distance"]
                v.cam.azimuth = clip.camera["azimuth"]
                v.cam.elevation = clip.camera["elevation"]
        tc, last = t0, time.perf_counter()
        while v.is_running():
            now = time.perf_counter()
            if not state["paused"]:
                tc += (now - last) * speed
                if tc > t1:
                    if not loop:
                        break
                    tc = t0
            last = now
            k = int(nearest(clip.t, np.array([tc]))[0])
            with v.lock():
                d.qpos[:] = clip.qpos[k]
                mujoco.mj_forward(m, d)
            if hasattr(v, "set_texts"):  # not under v.lock(): set_texts takes the viewer's lock itself
                v.set_texts(
                    (
                        None,
                        mujoco.mjtGridPos.mjGRID_BOTTOMLEFT,
                        clip.caption(k),
                        "paused (space)" if state["paused"] else f"x{speed:g} (space: pause)",
                    )
                )
            v.sync()
            shown += 1
            time.sleep(max(0.0, 1.0 / refresh_hz - (time.perf_counter() - now)))
    # the viewer runs in a daemon thread: let it tear its window down before the interpreter exits
    # (closing it under a running render thread crashed in GLX at exit)
    for th in ui_threads:
        th.join(timeout=5.0)
    return shown
