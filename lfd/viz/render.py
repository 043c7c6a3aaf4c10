"""Offscreen rendering of a clip to PNG frames, in a child process (``python -m lfd.viz.render JOB OUT``).

Like :mod:`lfd.synth.render`: the GL backend is fixed when ``mujoco`` is first imported and a
failing GL can take its process down, so the frames are rendered in a fresh interpreter, first
with ``MUJOCO_GL=egl`` (Mesa's EGL works without a GPU), then ``osmesa`` (``MUJOCO_GL`` set to
one of them is tried first). Unlike it, each frame is its own PNG (``frame_00000.png`` ...), with
a one-line caption drawn in the corner.

The job folder holds ``model.mjb`` (the compiled model, binary: no paths to resolve) and
``job.npz``: ``qpos`` (F, nq), ``captions`` (F,) str, ``width``, ``height``, ``shadows``, and the camera:
either ``camera`` (a named camera) or ``lookat`` (3,), ``distance``, ``azimuth``, ``elevation``
(a free camera, degrees).
"""

from __future__ import annotations

import functools
import os
import subprocess
import sys
from pathlib import Path

import numpy as np

from lfd.synth.render import raise_write_failed, write_failed

BACKENDS = ("egl", "osmesa")
FRAME_GLOB = "frame_*.png"


def frame_name(i: int) -> str:
    return f"frame_{i:05d}.png"


class RenderError(RuntimeError):
    """No offscreen GL backend could render the frames."""


@functools.lru_cache(maxsize=4)
def _font(size: int):
    from PIL import ImageFont

    try:
        return ImageFont.load_default(size=size)
    except (TypeError, OSError):  # Pillow < 10.1 or without FreeType: the bitmap font
        return ImageFont.load_default()


def _caption(img: np.ndarray, text: str) -> np.ndarray:
    if not text:
        return img
    from PIL import Image, ImageDraw

    im = Image.fromarray(img)
    draw = ImageDraw.Draw(im)
    font = _font(max(10, img.shape[0] // 32))
    x0, y0, x1, y1 = draw.textbbox((8, 6), text, font=font)
    draw.rectangle((x0 - 4, y0 - 3, x1 + 4, y1 + 3), fill=(0, 0, 0))
    draw.text((8, 6), text, fill=(255, 255, 255), font=font)
    return np.asarray(im)


def _child(job: str, out: str) -> None:
    """Render every frame of the job into ``out`` (runs in the child interpreter)."""
    import mujoco
    from PIL import Image

    job_dir, out_dir = Path(job), Path(out)
    m = mujoco.MjModel.from_binary_path(str(job_dir / "model.mjb"))
    d = mujoco.MjData(m)
    with np.load(job_dir / "job.npz", allow_pickle=False) as z:
        spec = {k: z[k] for k in z.files}
    width, height = int(spec["width"]), int(spec["height"])
    m.vis.global_.offwidth = max(int(m.vis.global_.offwidth), width)
    m.vis.global_.offheight = max(int(m.vis.global_.offheight), height)
    if "camera" in spec:
        cam: object = str(spec["camera"])
    else:
        cam = mujoco.MjvCamera()
        cam.type = mujoco.mjtCamera.mjCAMERA_FREE
        cam.lookat[:] = spec["lookat"]
        cam.distance = float(spec["distance"])
        cam.azimuth = float(spec["azimuth"])
        cam.elevation = float(spec["elevation"])
    r = mujoco.Renderer(m, height, width)
    if not bool(spec.get("shadows", True)):  # shadows are most of the cost of software (llvmpipe) GL
        r.scene.flags[mujoco.mjtRndFlag.mjRND_SHADOW] = False
    qpos, captions = spec["qpos"], spec["captions"]
    n = len(qpos)
    for i, q in enumerate(qpos):
        d.qpos[:] = q
        mujoco.mj_forward(m, d)
        r.update_scene(d, camera=cam)
        img = _caption(r.render(), str(captions[i]))
        Image.fromarray(img).save(out_dir / frame_name(i))
        if (i + 1) % 25 == 0 or i + 1 == n:
            print(f"rendered {i + 1}/{n}", flush=True)
    r.close()


def render_job(
    job_dir: Path, out_dir: Path, n_frames: int, timeout: float | None = None, progress=None, prefer: str | None = None
) -> str:
    """Render a prepared job into ``out_dir``; returns the GL backend that worked.

    ``prefer``: the backend to try first (default ``MUJOCO_GL`` if it names one of BACKENDS).
    ``progress(done)`` is called as the child reports frames. Raises RenderError naming what each
    backend said when none works.
    """
    out_dir.mkdir(parents=True, exist_ok=True)
    timeout = timeout if timeout is not None else 120.0 + 2.0 * n_frames
    wanted = prefer if prefer is not None else os.environ.get("MUJOCO_GL")
    order = ([wanted] if wanted in BACKENDS else []) + [b for b in BACKENDS if b != wanted]
    errors = []
    for backend in order:
        for f in out_dir.glob(FRAME_GLOB):
            f.unlink()
        env = {**os.environ, "MUJOCO_GL": backend, "PYOPENGL_PLATFORM": backend}
        p = subprocess.Popen(
            [sys.executable, "-m", "lfd.viz.render", str(job_dir), str(out_dir)],
            env=env,
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
        )
        try:
            import threading

            err_lines: list[str] = []
            t_err = threading.Thread(target=err_lines.extend, args=(p.stderr,), daemon=True)
            t_err.start()
            for line in p.stdout:
                if line.startswith("rendered ") and progress is not None:
                    progress(int(line.split()[1].split("/")[0]))
            p.wait(timeout=timeout)
            t_err.join(timeout=5)
        except subprocess.TimeoutExpired:
            p.kill()
            p.wait()
            errors.append(f"{backend}: timed out after {timeout:.0f} s")
            continue
        if p.returncode == 0 and len(list(out_dir.glob(FRAME_GLOB))) == n_frames:
            return backend
        raise_write_failed(p.returncode, err_lines)  # a full disk is no GL failure: named, no other backend
        tail = [s.strip() for s in err_lines if s.strip()]
        errors.append(f"{backend}: {tail[-1] if tail else 'exit ' + str(p.returncode)}")
    raise RenderError(
        "no offscreen GL backend worked ("
        + "; ".join(errors)
        + "); install EGL (apt-get install libegl1 libgl1-mesa-dri) or OSMesa (libosmesa6)"
    )


if __name__ == "__main__":  # pragma: no cover - exercised through render_job
    with write_failed(sys.argv[2]):
        _child(sys.argv[1], sys.argv[2])
