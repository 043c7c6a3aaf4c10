"""A real headless Chromium for the report tests: does the page render, does every image load.

Chromium comes from Debian's packages (``apt-get install chromium``; ``.ci/run`` installs it when
it is missing).  Without it the browser tests skip, naming the reason.
"""

from __future__ import annotations

import html
import json
import re
import shutil
import subprocess
import tempfile
from pathlib import Path

import pytest

FLAGS = [
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
]


def chromium() -> str:
    exe = shutil.which("chromium") or shutil.which("chromium-browser")
    if exe is None:
        pytest.skip(
            "chromium is not installed and could not be (.ci/run installs it: apt-get install -y chromium, as root)"
        )
    return exe


def _run(exe: str, *args: str, timeout: int = 120) -> subprocess.CompletedProcess:
    with tempfile.TemporaryDirectory(prefix="lfd_chromium_") as profile:
        return subprocess.run(
            [exe, *FLAGS, f"--user-data-dir={profile}", *args], capture_output=True, text=True, timeout=timeout
        )


def evaluate(page: Path, expression: str):
    """The JSON value of a JavaScript ``expression`` evaluated in ``page`` once Chromium has loaded it."""
    exe = chromium()
    probe = page.with_name(page.stem + ".probe.html")
    script = (
        f'<script>window.addEventListener("load", () => document.body.setAttribute("data-probe", '
        f"JSON.stringify({expression})));</script>"
    )
    probe.write_text(page.read_text().replace("</body>", script + "</body>"))
    r = _run(exe, "--dump-dom", probe.resolve().as_uri())
    probe.unlink()
    m = re.search(r'data-probe="([^"]*)"', r.stdout)
    assert r.returncode == 0 and m, f"chromium did not render {page}: {r.stderr[-2000:]}"
    return json.loads(html.unescape(m.group(1)))


def images_in_browser(page: Path) -> list[tuple[bool, int, str]]:
    """(complete, naturalWidth, alt) of every <img> of ``page`` once Chromium has loaded it (a broken
    image has naturalWidth 0)."""
    return [tuple(x) for x in evaluate(page, "Array.from(document.images, i => [i.complete, i.naturalWidth, i.alt])")]


def screenshot(page: Path, out: Path, size: str = "1280,2400") -> Path:
    """A PNG of ``page`` as Chromium draws it (kept as the test's artefact)."""
    r = _run(chromium(), f"--screenshot={out}", f"--window-size={size}", page.resolve().as_uri())
    assert r.returncode == 0 and out.is_file() and out.stat().st_size > 10_000, (
        f"no screenshot of {page}: {r.stderr[-2000:]}"
    )
    return out


def keep(shot: Path, name: str) -> Path:
    """Copy a test's screenshot out of its tmp dir (which pytest rotates away) and say where it is."""
    kept = Path(tempfile.gettempdir()) / "lfd-test-artefacts" / name
    kept.parent.mkdir(exist_ok=True)
    shutil.copy(shot, kept)
    print(f"report screenshot: {kept}")
    return kept
