"""Offscreen render of the task scene, run in a child process (``python -m lfd.synth.render``).

The GL backend is picked when ``mujoco`` is first imported, and a failing GL can take its process
down, so the picture is rendered in a fresh interpreter: first with ``MUJOCO_GL=egl``, then
``osmesa``. If neither works, the caller logs a warning and goes on without the picture. A child
that cannot write its output (a full disk, a read-only folder) says so in its last stderr line
(:func:`write_failed`) and the caller raises that ``OSError`` at once: no other backend is tried, and
the disk, not the GL, is named.

    python -m lfd.synth.render scene.xml frames.npz out.png
        frames.npz: qpos (F, nq), labels (F,) -> one image per frame, side by side, labelled, looking
        the way camera "overview" looks and framed so that the receptacle, the box and the whole gripper
        are in view
"""

from __future__ import annotations

import contextlib
import errno as errno_codes
import logging
import os
import subprocess
import sys
import tempfile
from collections.abc import Iterable
from pathlib import Path

import numpy as np

from lfd.plotting import DPI, pyplot, save_figure

log = logging.getLogger("lfd")
BACKENDS = ("egl", "osmesa")
WRITE_FAILED = "lfd-render: cannot write:"  # a child's last stderr line when writing its output failed
WRITE_FAILED_EXIT = 75  # and its exit code (EX_TEMPFAIL)


@contextlib.contextmanager
def write_failed(out: str):
    """In a render child writing ``out``: an OSError becomes one line ``WRITE_FAILED errno filename`` on
    stderr and exit code WRITE_FAILED_EXIT, so that the parent names the disk rather than the GL (a failed
    write of an open file names no file: then ``out``)."""
    try:
        yield
    except OSError as e:
        print(f"{WRITE_FAILED} {e.errno or 0} {e.filename or out}", file=sys.stderr, flush=True)
        sys.exit(WRITE_FAILED_EXIT)


def raise_write_failed(returncode: int, stderr_lines: Iterable[str]) -> None:
    """In the parent: raise the OSError a child reported through :func:`write_failed` (else nothing)."""
    if returncode != WRITE_FAILED_EXIT:
        return
    for line in reversed([s.strip() for s in stderr_lines if s.strip()]):
        if line.startswith(WRITE_FAILED):
            code, _, name = line[len(WRITE_FAILED) :].strip().partition(" ")
            code = int(code) if code.isdigit() else errno_codes.EIO
            raise OSError(code, os.strerror(code), name or None)


FRAMED_MAX_RADIUS_M = 0.5  # geoms larger than this (the table, the floor) are context, not what is framed


def framed_geoms(m) -> np.ndarray:
    """Ids of the geoms the scene figure keeps whole in view: every body's but the world's, bar the large ones."""
    import mujoco

    return np.flatnonzero(
        (m.geom_bodyid > 0) & (m.geom_type != mujoco.mjtGeom.mjGEOM_PLANE) & (m.geom_rbound < FRAMED_MAX_RADIUS_M)
    )


def _framing(m, d, qpos) -> tuple[np.ndarray, float, float, float]:
    """A free camera looking the way the scene's "overview" camera looks, placed so that every body but
    the world (receptacle, box, the whole gripper; not the table) is in view in every frame: (lookat, distance,
    azimuth, elevation), degrees."""
    import mujoco

    pts, keep = [], framed_geoms(m)
    for q in qpos:
        d.qpos[:] = q
        mujoco.mj_forward(m, d)
        r = m.geom_rbound[keep][:, None]
        pts += [d.geom_xpos[keep] - r, d.geom_xpos[keep] + r]
    pts = np.concatenate(pts)
    lo, hi = pts.min(0), pts.max(0)
    cam = m.camera("overview").id
    forward = -d.cam_xmat[cam].reshape(3, 3)[:, 2]  # a camera looks along its -z
    azimuth = np.degrees(np.arctan2(forward[1], forward[0]))
    elevation = np.degrees(np.arcsin(np.clip(forward[2], -1, 1)))
    radius = 0.5 * np.linalg.norm(hi - lo)
    distance = 1.1 * radius / np.sin(np.radians(m.vis.global_.fovy) / 2)
    return (lo + hi) / 2, float(distance), float(azimuth), float(elevation)


def _render(xml: str, frames: str, out: str, width: int = 640, height: int = 480) -> None:
    import mujoco

    m = mujoco.MjModel.from_xml_path(xml)
    d = mujoco.MjData(m)
    with np.load(frames) as z:
        qpos = z["qpos"]
        labels = [str(x) for x in z["labels"]] if "labels" in z.files else [""] * len(qpos)
    cam = mujoco.MjvCamera()
    cam.type = mujoco.mjtCamera.mjCAMERA_FREE
    lookat, cam.distance, cam.azimuth, cam.elevation = _framing(m, d, qpos)
    cam.lookat[:] = lookat
    r = mujoco.Renderer(m, height, width)
    imgs = []
    for q in qpos:
        d.qpos[:] = q
        mujoco.mj_forward(m, d)
        r.update_scene(d, camera=cam)
        imgs.append(r.render().copy())
    r.close()
    plt = pyplot()
    fig = plt.figure(figsize=(width * len(imgs) / DPI, height / DPI))
    for i, (img, label) in enumerate(zip(imgs, labels)):
        ax = fig.add_axes((i / len(imgs), 0, 1 / len(imgs), 1))
        ax.imshow(img)
        ax.set_axis_off()
        if label:  # the panel's letter and what it shows, on a box so it reads on any background
            ax.text(
                0.02,
                0.97,
                f"({chr(97 + i)}) {label}",
                transform=ax.transAxes,
                ha="left",
                va="top",
                fontsize=9,
                color="white",
                bbox=dict(facecolor="black", alpha=0.6, lw=0, pad=3),
            )
    save_figure(fig, out, fit=False)  # one pixel of the render per pixel of the PNG, and its PDF twin


def render_frames(
    xml_text: str, qpos: np.ndarray, out: Path, timeout: float = 120.0, labels: list[str] | None = None
) -> str | None:
    """Render ``qpos`` (F, nq) of the model ``xml_text`` into ``out`` (PNG, the frames side by side, each
    labelled "(a) <labels[0]>" ...); returns the GL backend or None."""
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    errors = []
    with tempfile.TemporaryDirectory(prefix="lfd_render_") as tmp:
        xml = Path(tmp) / "scene.xml"
        xml.write_text(xml_text)
        frames = Path(tmp) / "frames.npz"
        qpos = np.atleast_2d(qpos)
        np.savez(frames, qpos=qpos, labels=np.array(labels if labels is not None else [""] * len(qpos)))
        wanted = os.environ.get("MUJOCO_GL")
        order = ([wanted] if wanted in BACKENDS else []) + [b for b in BACKENDS if b != wanted]
        for backend in order:
            env = {**os.environ, "MUJOCO_GL": backend, "PYOPENGL_PLATFORM": backend}
            try:
                p = subprocess.run(
                    [sys.executable, "-m", "lfd.synth.render", str(xml), str(frames), str(out)],
                    env=env,
                    capture_output=True,
                    text=True,
                    timeout=timeout,
                )
            except subprocess.TimeoutExpired:
                errors.append(f"{backend}: timed out")
                continue
            if p.returncode == 0 and out.is_file():
                return backend
            raise_write_failed(p.returncode, p.stderr.splitlines())
            tail = (p.stderr or p.stdout).strip().splitlines()
            errors.append(f"{backend}: {tail[-1] if tail else 'exit ' + str(p.returncode)}")
    log.warning(
        "scene render skipped: no offscreen GL worked (%s); install EGL (libegl1) or OSMesa (libosmesa6)",
        "; ".join(errors),
    )
    return None


if __name__ == "__main__":  # pragma: no cover - exercised through render_frames
    with write_failed(sys.argv[3]):
        _render(*sys.argv[1:4])
