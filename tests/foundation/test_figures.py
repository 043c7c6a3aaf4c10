"""The look every figure shares: PNG at >= 200 dpi plus a PDF twin, the Okabe-Ito palette, and a
report.html that is one self-contained file which a real browser renders with every image."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
from PIL import Image

from lfd.pipeline import run
from lfd.plotting import CYCLE, DPI, FAILURE, OKABE_ITO, SUCCESS, pyplot, save_figure
from lfd.sim.plots import plot_displacement
from lfd.stage import StageResult, StageSpec
from lfd.stages import analysis
from tests.foundation.browser import images_in_browser, keep, screenshot
from tests.foundation.test_report import CfgA

TAB_RED, TAB_GREEN = (214, 39, 40), (44, 160, 44)  # matplotlib's default red and green


def _rgb(hex_colour: str) -> tuple[int, int, int]:
    return tuple(int(hex_colour[i : i + 2], 16) for i in (1, 3, 5))


def _colours(png: Path) -> set[tuple[int, int, int]]:
    a = np.asarray(Image.open(png).convert("RGB")).reshape(-1, 3)
    return {tuple(int(v) for v in c) for c in np.unique(a, axis=0)}


def test_a_saved_figure_is_a_png_at_200_dpi_and_a_pdf(tmp_path):
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(4, 3))
    ax.plot([0, 1], [0, 1])
    ax.set_title("a title long enough to reach the edge of a small figure if nothing made room for it")
    p = save_figure(fig, tmp_path / "line.png", dpi=90)  # asking for less still gives the paper's 200
    im = Image.open(p)
    assert min(im.info["dpi"]) >= DPI - 1 and im.size[0] >= 4 * DPI * 0.9, (im.info, im.size)
    assert (tmp_path / "line.pdf").read_bytes()[:5] == b"%PDF-"
    again = tmp_path / "again.png"
    plt2 = pyplot()
    fig2, ax2 = plt2.subplots(figsize=(4, 3))
    ax2.plot([0, 1], [0, 1])
    ax2.set_title(ax.get_title())
    save_figure(fig2, again)
    assert again.with_suffix(".pdf").read_bytes() == (tmp_path / "line.pdf").read_bytes(), "the PDF is reproducible"
    # the title is inside the image: the top rows hold dark title pixels, not a clipped edge
    top = np.asarray(im.convert("L"))[: im.size[1] // 8]
    assert (top < 100).any()


def test_lines_take_the_okabe_ito_colours():
    plt = pyplot()
    fig, ax = plt.subplots()
    lines = [ax.plot([0, 1], [i, i])[0] for i in range(3)]
    plt.close(fig)
    assert [ln.get_color() for ln in lines] == CYCLE[:3]
    assert set(CYCLE) == set(OKABE_ITO.values())


def test_replay_outcomes_are_blue_and_vermillion_not_red_and_green(tmp_path):
    disp = np.array([[0.002, 0.001, 0.05], [-0.003, 0.004, -0.08], [0.001, -0.002, 0.1]])
    p = Path(plot_displacement(tmp_path / "replay_displacement.png", disp, np.array([True, False, True])))
    seen = _colours(p)
    assert _rgb(SUCCESS) in seen and _rgb(FAILURE) in seen
    assert TAB_RED not in seen and TAB_GREEN not in seen
    assert p.with_suffix(".pdf").is_file()


def _two_figures(ctx, inputs):
    disp = np.array([[0.002, 0.001, 0.05], [-0.003, 0.004, -0.08]])
    a = Path(plot_displacement(ctx.figure_path("replay_displacement.png"), disp, np.array([True, False])))
    plt = pyplot()
    fig, ax = plt.subplots()
    ax.plot(np.arange(5) ** 2)
    b = save_figure(fig, ctx.figure_path("a_plugin_figure.png"))
    return StageResult({}, {"n_trials": 2}, [str(q.relative_to(ctx.run_dir)) for q in (a, b)])


def test_report_html_is_self_contained_and_every_image_loads_in_chromium(tmp_path):
    specs = (StageSpec("demos", ("demos",), (), _two_figures), analysis.SPEC)
    run(CfgA(stages=["demos", "analysis"], progress=False, seed=3), tmp_path, specs=specs, echo=lambda m: None)
    page = tmp_path / "report.html"
    text = page.read_text()
    srcs = re.findall(r'<img src="([^"]*)"', text)
    assert len(srcs) == 2 and all(s.startswith("data:image/png;base64,") for s in srcs), "no external image"
    assert "Figure 1. Replay displacements." in text and "vermillion" in text, "a caption from the figure table"
    assert "Figure 2. a plugin figure." in text, "an unknown figure is still captioned by its name"
    images = images_in_browser(page)
    assert len(images) == 2 and all(ok and width > 100 and alt for ok, width, alt in images), images
    shot = screenshot(page, tmp_path / "report_screenshot.png")
    keep(shot, "report_screenshot.png")
    assert len(_colours(shot)) > 50, "the page drew more than a blank canvas"
