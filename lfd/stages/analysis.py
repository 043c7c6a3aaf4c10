"""The analysis stage: the final table and the report of everything that ran before it."""
from __future__ import annotations

from lfd.analysis.report import format_table, write_report
from lfd.stage import StageResult, StageSpec


def run_analysis(ctx, inputs) -> StageResult:
    figures = [f for f in ctx.figures if (ctx.run_dir / f).exists()]  # published by the runner
    written = []
    if ctx.cfg.analysis.report:
        cfg = ctx.cfg.model_dump(mode="json")
        written = write_report(ctx.run_dir, ctx.summary, cfg, figures, ctx.cfg.analysis.formats)
    return StageResult({}, {"table": format_table(ctx.summary).splitlines(), "report": [p.name for p in written],
                            "figures": figures})


# analysis reads whatever ran from ctx.summary and ctx.store, so it needs no stage
SPEC = StageSpec("analysis", ("analysis",), (), run_analysis, cache=False)
