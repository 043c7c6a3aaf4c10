"""report.html in a real headless Chromium: the markdown sections ("What decides success", "Haptic
signatures", the notes) are HTML headings, lists and tables, not markdown text in a <pre>, and the
page does not run off its right edge."""

from __future__ import annotations

import numpy as np

from lfd.analysis.outcomes import outcome_statistics
from lfd.analysis.report import write_report
from tests.foundation.browser import evaluate, keep, screenshot

# every <pre> whose text has a markdown table row, every literal markdown heading, the tables and
# headings the page has, and whether anything is wider than the window
PROBE = """{
  pre_tables: Array.from(document.querySelectorAll("pre")).filter(p => /^\\s*\\|.*\\|\\s*$/m.test(p.textContent)
      && /\\|\\s*:?-{3,}/.test(p.textContent)).length,
  literal_headings: (document.body.innerText.match(/^#{2,3} /mg) || []).length,
  headings: Array.from(document.querySelectorAll("h2"), h => h.textContent),
  tables: Array.from(document.querySelectorAll("table"), t => [t.rows.length, t.rows[0].cells.length,
      t.rows[0].cells[0].textContent]),
  overflow: document.documentElement.scrollWidth - window.innerWidth,
}"""


def _summary() -> dict:
    rng = np.random.default_rng(0)
    n = 30
    table = {"dx_mm": rng.normal(0, 3, n), "dy_mm": rng.normal(0, 3, n), "dyaw_deg": rng.normal(0, 5, n)}
    table["success"] = np.abs(table["dy_mm"]) < 3
    return {
        "config_hash": "abc",
        "stages": {"replay": {"seconds": 1.0}, "analysis": {"seconds": 0.1}},
        "replay": {"warnings": ["a warning with a unit N*m and a <tag>"], "success_rate": 0.6},
        "analysis": {"outcomes": outcome_statistics(table), "notes": ["a note right under a table"]},
    }


def test_outcome_tables_render_as_html_tables_in_chromium(tmp_path):
    write_report(tmp_path, _summary(), {"seed": 0}, [])
    page = tmp_path / "report.html"
    got = evaluate(page, PROBE)
    shot = keep(screenshot(page, tmp_path / "report_tables.png", size="1280,3000"), "report_tables.png")
    assert got["pre_tables"] == 0, f"a markdown table in a <pre> (screenshot {shot})"
    assert got["literal_headings"] == 0, f"'## ' printed as text (screenshot {shot})"
    assert {"What decides success", "Haptic signatures", "Warnings"} <= set(got["headings"]), got["headings"]
    attribution = [t for t in got["tables"] if t[2] == "component"]
    assert attribution and attribution[0][0] == 4 and attribution[0][1] == 5, got["tables"]  # header + 3 components
    assert got["overflow"] <= 0, f"the page is {got['overflow']} px wider than the window (screenshot {shot})"
    text = page.read_text()
    assert "N*m" in text and "&lt;tag&gt;" in text, "units keep their '*'; a name is shown, not run as HTML"
    assert "<li>note: a note right under a table</li>" in text
    assert "<details>" in text and '"success_rate": 0.6' in text, "the page carries summary.json, as report.md does"


def test_figures_explain_what_they_draw():
    """Continuous joints get no ±2π 'limits'; the heatmap's heading arrow is in its legend; the ±2σ
    band is drawn over thirty replays, opaque enough to see."""
    from matplotlib.collections import PolyCollection

    from lfd.analysis.haptics import wrench_band_figure
    from lfd.placement.plots import joints_figure

    t = np.linspace(0, 1, 50)
    q = 0.2 * np.sin(np.outer(t, np.arange(1, 8)))
    lim = np.full(7, 2 * np.pi)
    cont = np.array([True, False] * 3 + [True])
    fig = joints_figure(t, q, -lim, lim, q, np.ones(7), cont)
    for i, ax in enumerate(fig.axes[0:14:2]):
        dashed = [ln for ln in ax.lines if ln.get_linestyle() == "--"]
        assert (len(dashed) == 0) == cont[i], i
        if cont[i]:
            assert ax.get_ylim()[1] < 1.0 and "continuous" in " ".join(x.get_text() for x in ax.texts)

    W = np.zeros((50, 6))
    cov = np.tile(np.eye(6), (50, 1, 1))
    fig = wrench_band_figure(t, W, cov, t, np.random.default_rng(0).normal(0, 1, (30, 50, 6)), np.arange(30) % 2 == 0)
    ax = fig.axes[0]
    band = [c for c in ax.collections if isinstance(c, PolyCollection)][0]
    replay_z = max(ln.get_zorder() for ln in ax.lines if ln.get_color() != "#000000")
    assert band.get_alpha() >= 0.3 and band.get_zorder() > replay_z
    assert sum(ln.get_linestyle() == ":" for ln in ax.lines) == 2, "the band's edges are drawn"


def test_heatmap_legend_names_the_heading_arrow():
    from types import SimpleNamespace

    from lfd.placement.plots import heatmap_figure

    xs, ys = np.meshgrid(np.linspace(-1, 1, 3), np.linspace(-1, 1, 3))
    bases = np.stack([xs.ravel(), ys.ravel(), np.zeros(9)], 1)
    grid = SimpleNamespace(score=np.arange(9.0), bases=bases, reason=np.array(["ok"] * 9))
    fig = heatmap_figure(grid, (1, 3, 3), [], np.array([0.0, 0.5, np.pi / 2]), np.zeros((5, 3)))
    labels = [t.get_text() for t in fig.axes[0].get_legend().get_texts()]
    assert any("heading" in s and "+90°" in s for s in labels), labels


def test_figure_captions_name_the_tasks_parts(tmp_path):
    from lfd.analysis.report import figure_text

    _, box = figure_text("figures/replay_displacement.png", ("box", "receptacle"))
    _, peg = figure_text("figures/demos_scene.png", ("peg", "hole block"))
    assert box.startswith("Start offset of the box in each replay trial")
    assert "carrying the peg" in peg and "hole block (blue), peg (orange)" in peg and "{" not in peg
    (tmp_path / "figures").mkdir()
    (tmp_path / "figures" / "replay_displacement.png").write_bytes(b"")
    write_report(tmp_path, _summary(), {"seed": 0}, ["figures/replay_displacement.png"], ("md",), ("peg", "hole"))
    assert "Start offset of the peg in each replay trial" in (tmp_path / "report.md").read_text()
