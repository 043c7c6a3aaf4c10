"""``lfd-view``: play a saved replay or demonstration in MuJoCo's viewer, or render it to frames/video.

    lfd-view RUN_DIR [--what replay|demo] [--trial N] [--speed 1.0]
             [--out FOLDER] [--video] [--fps 30] [--width 640 --height 480]
             [--start S] [--end S] [--max-frames N] [--camera NAME] [--no-shadows] [--once]

With a display (``DISPLAY`` or ``WAYLAND_DISPLAY`` set) and neither ``--out`` nor ``--video``:
``mujoco.viewer.launch_passive``, positions set from the artefact at real time x ``--speed``
(kinematics only: ``mj_forward``), looping (``--once``: to the end); space pauses, Tab and
Shift+Tab show the viewer's panels. Otherwise the clip is sampled at
``--fps`` frames per second of video, i.e. every ``speed / fps`` seconds of the artefact's clock,
and rendered offscreen (EGL, then OSMesa, in a child process: :mod:`lfd.viz.render`) to
``frame_00000.png`` ... in ``--out`` (default ``RUN_DIR/view/<what>_<trial>/``). ``--video`` also
writes ``<what>_<trial>.mp4`` there with ffmpeg (on PATH, or the one ``imageio-ffmpeg`` ships),
else an animated GIF (Pillow).

What is shown: :mod:`lfd.viz.clips`. Errors (no such run, a missing stage, a trial out of range)
are one line on stderr, exit code 2.
"""

from __future__ import annotations

import argparse
import os
import shutil
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

import numpy as np

from lfd.errors import LfdError
from lfd.rundir import os_error_line, probe_write
from lfd.safe_io import OutFolder
from lfd.viz.clips import Clip, ViewError, check_camera, demo_clip, replay_clip
from lfd.viz.render import FRAME_GLOB, RenderError, frame_name, render_job


def has_display() -> bool:
    return bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))


def load_clip(run_dir: str | Path, what: str = "replay", trial: int = 0) -> Clip:
    if what == "replay":
        return replay_clip(run_dir, trial)
    if what == "demo":
        return demo_clip(run_dir, trial)
    raise ViewError(f"--what {what!r}: expected 'replay' or 'demo'")


def nearest(t: np.ndarray, times: np.ndarray) -> np.ndarray:
    """Index of the sample of ``t`` (sorted) nearest to each of ``times``."""
    i = np.clip(np.searchsorted(t, times), 1, len(t) - 1) if len(t) > 1 else np.zeros(len(times), int)
    if len(t) > 1:
        i = np.where(np.abs(times - t[i - 1]) <= np.abs(t[i] - times), i - 1, i)
    return i.astype(int)


def _window(t: np.ndarray, start: float | None, end: float | None) -> tuple[float, float]:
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
    t0, t1 = _window(t, start, end)
    n = float(np.floor((t1 - t0) * fps / speed + 1e-9)) + 1
    if max_frames is not None:
        n = min(n, max_frames)
    if not np.isfinite(n) or n > MAX_FRAMES:  # counted before anything is allocated
        raise ViewError(
            f"--fps {fps:g} --speed {speed:g}: {n:.3g} frames for {t1 - t0:.2f} s of the clip, more than "
            f"{MAX_FRAMES}; lower --fps, raise --speed or pass --max-frames"
        )
    return t0 + np.arange(int(n)) * speed / fps


# -- offscreen -------------------------------------------------------------------------------------------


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


# -- on screen -------------------------------------------------------------------------------------------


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
    t0, t1 = _window(clip.t, start, end)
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


# -- command line ----------------------------------------------------------------------------------------


def _positive(kind):
    def parse(s: str):
        v = kind(s)
        if not v > 0:
            raise argparse.ArgumentTypeError(f"{s!r}: expected a number > 0")
        return v

    return parse


def parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="lfd-view",
        description="Play a saved replay or demonstration of an lfd run in MuJoCo's viewer; "
        "without a display (or with --out/--video) render PNG frames and optionally a video.",
    )
    p.add_argument("run_dir", metavar="RUN_DIR", help="an lfd run directory (the run_dir= of `lfd`)")
    p.add_argument(
        "--what", choices=("replay", "demo"), default="replay", help="replay trial or demonstration (default replay)"
    )
    p.add_argument("--trial", type=int, default=0, help="trial index in the artefact (default 0)")
    p.add_argument("--speed", type=_positive(float), default=1.0, help="playback speed, x real time (default 1)")
    p.add_argument(
        "--out",
        type=Path,
        default=None,
        help="folder for the frames (default RUN_DIR/view/<what>_<trial>/); implies offscreen rendering",
    )
    p.add_argument("--video", action="store_true", help="also write <what>_<trial>.mp4 (ffmpeg) or .gif")
    p.add_argument("--fps", type=_positive(float), default=30.0, help="frames per second of video (default 30)")
    p.add_argument("--width", type=_positive(int), default=640)
    p.add_argument("--height", type=_positive(int), default=480)
    p.add_argument("--start", type=float, default=None, help="start at this time of the artefact's clock, s")
    p.add_argument("--end", type=float, default=None, help="stop at this time of the artefact's clock, s")
    p.add_argument("--max-frames", type=_positive(int), default=None, help="render at most this many frames")
    p.add_argument(
        "--camera",
        default=None,
        help="a named camera of the model (e.g. overview); default: a free camera fitted to the clip",
    )
    p.add_argument(
        "--no-shadows",
        action="store_true",
        help="offscreen: no shadows (faster with software GL; docs/viewer.md has the timings)",
    )
    p.add_argument("--once", action="store_true", help="viewer: stop at the end instead of looping")
    return p


def writable_out(out: Path, default: bool) -> None:
    """Create the frames folder and write a probe there before rendering anything (ViewError)."""
    try:
        probe_write(out)
    except OSError as e:
        hint = "the run directory is not writable: pass --out FOLDER" if default else "choose another --out"
        raise ViewError(f"{out}: cannot write frames there ({e.strerror or e}); {hint}") from None


def _neutral_gl() -> str | None:
    """Take MUJOCO_GL out of this process's environment before mujoco is imported; returns it.

    ``import mujoco`` loads the GL backend MUJOCO_GL names and fails if that library is missing
    (e.g. ``osmesa`` without libosmesa6). This process only compiles models (and, with a display,
    runs the GLFW viewer), so it imports mujoco with the default; the offscreen backend is chosen
    in the render child, the one named here first.
    """
    wanted = os.environ.get("MUJOCO_GL")
    if wanted and "mujoco" not in sys.modules:
        del os.environ["MUJOCO_GL"]
        if os.environ.get("PYOPENGL_PLATFORM") == wanted:
            del os.environ["PYOPENGL_PLATFORM"]
    return wanted


def main(argv: list[str] | None = None) -> int:
    a = parser().parse_args(argv)
    prefer = _neutral_gl()
    try:
        clip = load_clip(a.run_dir, a.what, a.trial)
        check_camera(clip, a.camera)
        for n in clip.notes:
            print(f"lfd-view: {n}")
        if has_display() and a.out is None and not a.video:
            try:
                shown = play(clip, speed=a.speed, start=a.start, end=a.end, loop=not a.once, camera=a.camera)
                print(f"lfd-view: showed {shown} frames of {clip.title}")
                return 0
            except ViewError:
                raise
            except Exception as e:  # no usable GL on this display: render instead
                print(
                    f"lfd-view: the viewer did not start ({type(e).__name__}: {e}); rendering offscreen instead",
                    file=sys.stderr,
                )
        if not np.isfinite(clip.qpos).all():
            raise ViewError(
                f"{a.run_dir}: the {a.what} of trial {a.trial} holds non-finite joint positions; "
                f"nothing to show (the stored artefact is damaged or the run failed)"
            )
        out = a.out if a.out is not None else Path(a.run_dir) / "view" / f"{a.what}_{a.trial}"
        writable_out(out, a.out is None)
        guard = OutFolder(out, "--out")  # nothing the user put there is overwritten or deleted
        n = len(frame_times(clip.t, a.fps, a.speed, a.start, a.end, a.max_frames))
        stem = f"{a.what}_{a.trial}"
        guard.check_all(
            [frame_name(i) for i in range(n)] + ([f"{stem}.mp4", f"{stem}.gif"] if a.video else []), [FRAME_GLOB]
        )
        frames, backend = render_clip(
            clip,
            out,
            fps=a.fps,
            speed=a.speed,
            width=a.width,
            height=a.height,
            start=a.start,
            end=a.end,
            max_frames=a.max_frames,
            camera=a.camera,
            shadows=not a.no_shadows,
            prefer=prefer,
        )
        print(
            f"lfd-view: {len(frames)} frames ({a.width}x{a.height}, {backend}) of {clip.title} -> {out}/"
            f"{FRAME_GLOB.replace('*', '#####')}"
        )
        guard.adopt(frames)
        if a.video:
            video, note = make_video(frames, out / stem, a.fps)
            guard.adopt([video])
            print(f"lfd-view: {note}")
        return 0
    except LfdError as e:  # ViewError, or a stored artefact lfd refuses to read
        print(f"lfd-view: {e}", file=sys.stderr)
        return e.exit_code
    except RenderError as e:
        print(f"lfd-view: {e}", file=sys.stderr)
        return 1
    except OSError as e:
        line = os_error_line(e)
        if line is None:
            raise
        print(f"lfd-view: {line}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
