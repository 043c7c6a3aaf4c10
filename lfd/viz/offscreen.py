"""``lfd-view`` without a display (or with ``--out`` / ``--video``): the clip sampled at ``--fps`` frames
per second of video, i.e. every ``speed / fps`` seconds of the artefact's clock
(:mod:`lfd.viz.timeline`), and rendered offscreen (EGL, then OSMesa, in a child process:
:mod:`lfd.viz.render`) to ``frame_00000.png`` ...; ``--video`` also writes ``<what>_<trial>.mp4``
with ffmpeg (on PATH, or the one ``imageio-ffmpeg`` ships), else an animated GIF (Pillow).
"""

from __future__ import annotations

import shutil
import subprocess
import tempfile
from pathlib import Path

import numpy as np

from lfd.viz.clips import Clip, check_camera
from lfd.viz.render import frame_name, render_job
from lfd.viz.timeline import frame_times, nearest


def render_clip(
    clip: Clip,
    out: Path,
    *,
    fps: float = 30.0,
    speed: float = 1.0,
    width: int = 640,
    height: int = 480,
    start: float | None = None,
    end: float | None = None,
    max_frames: int | None = None,
    camera: str | None = None,
    shadows: bool = True,
    progress: bool = True,
    prefer: str | None = None,
) -> tuple[list[Path], str]:
    """Render the clip's frames as PNGs into ``out``; (frame paths, GL backend)."""
    import mujoco

    times = frame_times(clip.t, fps, speed, start, end, max_frames)
    idx = nearest(clip.t, times)
    check_camera(clip, camera)
    out.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(prefix="lfd_view_") as tmp:
        job = Path(tmp)
        mujoco.mj_saveModel(clip.model, str(job / "model.mjb"), None)
        cam = {"camera": np.array(camera)} if camera else {k: np.asarray(v, float) for k, v in clip.camera.items()}
        np.savez(
            job / "job.npz",
            qpos=clip.qpos[idx],
            captions=np.array([clip.caption(k) for k in idx]),
            width=width,
            height=height,
            shadows=shadows,
            **cam,
        )
        bar = None
        if progress:
            from tqdm.auto import tqdm

            bar = tqdm(
                total=len(idx), desc=f"rendering {clip.what} {clip.trial}", unit="frame", leave=False, disable=None
            )

        def tick(done: int) -> None:
            if bar is not None:
                bar.update(done - bar.n)

        try:
            backend = render_job(job, out, len(idx), progress=tick, prefer=prefer)
        finally:
            if bar is not None:
                bar.close()
    return [out / frame_name(i) for i in range(len(idx))], backend


def ffmpeg_exe() -> str | None:
    exe = shutil.which("ffmpeg")
    if exe:
        return exe
    try:
        import imageio_ffmpeg

        return imageio_ffmpeg.get_ffmpeg_exe()
    except Exception:  # not installed, or its binary is missing
        return None


def make_video(frames: list[Path], path_stem: Path, fps: float) -> tuple[Path, str]:
    """MP4 with ffmpeg if there is one, else an animated GIF; (path, a one-line note)."""
    exe = ffmpeg_exe()
    if exe:
        mp4 = path_stem.with_suffix(".mp4")
        cmd = [
            exe,
            "-y",
            "-loglevel",
            "error",
            "-framerate",
            f"{fps:g}",
            "-i",
            str(frames[0].parent / "frame_%05d.png"),
            "-frames:v",
            str(len(frames)),
            "-c:v",
            "libx264",
            "-pix_fmt",
            "yuv420p",
            "-vf",
            "pad=ceil(iw/2)*2:ceil(ih/2)*2",
            str(mp4),
        ]
        p = subprocess.run(cmd, capture_output=True, text=True)
        if p.returncode == 0 and mp4.is_file():
            return mp4, f"video (ffmpeg {exe}): {mp4}"
        why = (p.stderr.strip().splitlines() or [f"exit {p.returncode}"])[-1]
        note = f"ffmpeg failed ({why}); wrote a GIF instead"
    else:
        note = "no ffmpeg (not on PATH, imageio-ffmpeg not installed): wrote a GIF instead of an MP4"
    from PIL import Image

    gif = path_stem.with_suffix(".gif")
    ims = [Image.open(f).convert("RGB").quantize(colors=256, method=Image.Quantize.MEDIANCUT) for f in frames]
    ims[0].save(gif, save_all=True, append_images=ims[1:], duration=max(20, int(round(1000 / fps))), loop=0)
    return gif, f"{note}: {gif}"
