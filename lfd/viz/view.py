"""``lfd-view``: play a saved replay or demonstration in MuJoCo's viewer, or render it to frames/video.

    lfd-view RUN_DIR [--what replay|demo] [--trial N] [--speed 1.0]
             [--out FOLDER] [--video] [--fps 30] [--width 640 --height 480]
             [--start S] [--end S] [--max-frames N] [--camera NAME] [--no-shadows] [--once]

With a display (``DISPLAY`` or ``WAYLAND_DISPLAY`` set) and neither ``--out`` nor ``--video``: the
viewer (:mod:`lfd.viz.player`). Otherwise the clip is rendered offscreen (:mod:`lfd.viz.offscreen`)
to ``frame_00000.png`` ... in ``--out`` (default ``RUN_DIR/view/<what>_<trial>/``), with ``--video``
also ``<what>_<trial>.mp4`` (or an animated GIF) there.

What is shown: :mod:`lfd.viz.clips`. Errors (no such run, a missing stage, a trial out of range)
are one line on stderr, exit code 2.
"""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

import numpy as np

from lfd.errors import LfdError
from lfd.rundir import os_error_line, probe_write
from lfd.safe_io import OutFolder
from lfd.viz.clips import Clip, ViewError, check_camera, demo_clip, replay_clip
from lfd.viz.offscreen import make_video, render_clip
from lfd.viz.player import play
from lfd.viz.render import FRAME_GLOB, RenderError, frame_name
from lfd.viz.timeline import frame_times


def has_display() -> bool:
    return bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))


def load_clip(run_dir: str | Path, what: str = "replay", trial: int = 0) -> Clip:
    if what == "replay":
        return replay_clip(run_dir, trial)
    if what == "demo":
        return demo_clip(run_dir, trial)
    raise ViewError(f"--what {what!r}: expected 'replay' or 'demo'")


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
