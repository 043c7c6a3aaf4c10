import numpy as np

from lfd.analysis.report import AnalysisConfig
from lfd.pipeline import run
from lfd.plotting import pyplot, save_figure
from lfd.stage import StageResult, StageSpec
from lfd.stages import analysis
from lfd.summary_table import format_table
from lfd.world.tasks.box_in_box import BoxInBox
from tests.foundation.test_pipeline import SPECS, Cfg


class CfgA(Cfg):
    """The runner's test config with what the analysis stage reads (its own section, the task)."""

    analysis: AnalysisConfig = AnalysisConfig()
    task: BoxInBox = BoxInBox()  # its parts' names label the report's figures


def _fig_stage(ctx, inputs):
    plt = pyplot()
    fig, ax = plt.subplots()
    ax.plot(np.arange(3))
    p = save_figure(fig, ctx.figure_path("line.png"))
    return StageResult({}, {"n_trials": 3}, [str(p.relative_to(ctx.run_dir))])


SPECS_A = (
    StageSpec("demos", ("demos",), (), _fig_stage),
    *SPECS[1:0],
    analysis.SPEC,
)


def test_report_links_every_figure_and_embeds_the_config(tmp_path):
    cfg = CfgA(stages=["demos", "analysis"], progress=False, seed=7)
    out = []
    s = run(cfg, tmp_path, specs=SPECS_A, echo=out.append)
    md = (tmp_path / "report.md").read_text()
    html = (tmp_path / "report.html").read_text()
    assert "![line](figures/line.png)" in md and 'data-file="figures/line.png"' in html
    assert (tmp_path / "figures/line.pdf").is_file(), "the vector twin is published with the PNG"
    assert '<img src="data:image/png;base64,' in html and 'src="figures' not in html, "the image is embedded"
    assert "seed: 7" in md and "seed: 7" in html
    assert s["analysis"]["figures"] == ["figures/line.png"]
    assert "trials 3" in out[-1] and "run directory" in out[-1], "the final table is printed"
    # analysis always reruns (it reads everything), the figure stage is cached
    s2 = run(cfg, tmp_path, specs=SPECS_A, echo=lambda m: None)
    assert s2["stages"]["demos"]["cached"] and not s2["stages"]["analysis"]["cached"]


def test_table_shows_headlines_of_each_stage():
    summary = {
        "stages": {"replay": {"seconds": 12.0, "cached": False}, "placement": {"seconds": 3.0, "cached": True}},
        "replay": {"success_rate": 0.7, "ci95": [0.52, 0.83]},
        "placement": {"best": {"x": 0.5, "y": -0.25}},
    }
    t = format_table(summary)
    assert "success 70%" in t and "95% CI [0.52, 0.83]" in t
    assert "base x +0.50 m" in t and "3.00 s (cached)" in t
