"""Offscreen render of the task scene, run in a child process (``python -m lfd.synth.render``).

The GL backend is picked when ``mujoco`` is first imported, and a failing GL can take its process
down, so the picture is rendered in a fresh interpreter: first with ``MUJOCO_GL=egl``, then
``osmesa``. If neither works, the caller logs a warning and goes on without the picture.

    python -m lfd.synth.render scene.xml frames.npz out.png
        frames.npz: qpos (F, nq) -> one image per frame, side by side, from camera "overview"
"""
from __future__ import annotations

import logging
import os
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

from lfd.plotting import DPI, pyplot, save_figure

log = logging.getLogger("lfd")
BACKENDS = ("egl", "osmesa")


def _render(xml: str, frames: str, out: str, width: int = 640, height: int = 480) -> None:
    import mujoco

    m = mujoco.MjModel.from_xml_path(xml)
    d = mujoco.MjData(m)
    qpos = np.load(frames)["qpos"]
    r = mujoco.Renderer(m, height, width)
    imgs = []
    for q in qpos:
        d.qpos[:] = q
        mujoco.mj_forward(m, d)
        r.update_scene(d, camera="overview")
        imgs.append(r.render().copy())
    r.close()
    img = np.concatenate(imgs, axis=1)
    plt = pyplot()
    fig = plt.figure(figsize=(img.shape[1] / DPI, img.shape[0] / DPI))
    ax = fig.add_axes((0, 0, 1, 1))
    ax.imshow(img)
    ax.set_axis_off()
    save_figure(fig, out, fit=False)  # one pixel of the render per pixel of the PNG, and its PDF twin


def render_frames(xml_text: str, qpos: np.ndarray, out: Path, timeout: float = 120.0) -> str | None:
    """Render ``qpos`` (F, nq) of the model ``xml_text`` into ``out`` (PNG); returns the GL backend or None."""
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    errors = []
    with tempfile.TemporaryDirectory(prefix="lfd_render_") as tmp:
        xml = Path(tmp) / "scene.xml"
        xml.write_text(xml_text)
        frames = Path(tmp) / "frames.npz"
        np.savez(frames, qpos=np.atleast_2d(qpos))
        wanted = os.environ.get("MUJOCO_GL")
        order = ([wanted] if wanted in BACKENDS else []) + [b for b in BACKENDS if b != wanted]
        for backend in order:
            env = {**os.environ, "MUJOCO_GL": backend, "PYOPENGL_PLATFORM": backend}
            try:
                p = subprocess.run([sys.executable, "-m", "lfd.synth.render", str(xml), str(frames), str(out)],
                                   env=env, capture_output=True, text=True, timeout=timeout)
            except subprocess.TimeoutExpired:
                errors.append(f"{backend}: timed out")
                continue
            if p.returncode == 0 and out.is_file():
                return backend
            tail = (p.stderr or p.stdout).strip().splitlines()
            errors.append(f"{backend}: {tail[-1] if tail else 'exit ' + str(p.returncode)}")
    log.warning("scene render skipped: no offscreen GL worked (%s); install EGL (libegl1) or OSMesa (libosmesa6)",
                "; ".join(errors))
    return None


if __name__ == "__main__":  # pragma: no cover - exercised through render_frames
    _render(*sys.argv[1:4])
