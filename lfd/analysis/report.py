"""The end of a run: the compact table printed to the terminal and the self-contained report.

The report (``report.md`` and ``report.html``) links every figure the stages wrote and embeds the
exact validated config, so a run directory explains itself.
"""
from __future__ import annotations

import html
import json
from pathlib import Path
from typing import Any, Literal

import yaml
from pydantic import Field

from lfd.analysis.notes import notes_md
from lfd.config import register_section
from lfd.registry import Params


class AnalysisConfig(Params):
    report: bool = Field(True, description="write report.md and report.html into the run directory")
    formats: list[Literal["md", "html"]] = ["md", "html"]


register_section("analysis", AnalysisConfig)

# The figures of merit each stage contributes to the final table: (label, key path, format).
HEADLINES: dict[str, list[tuple[str, str, str]]] = {
    "demos": [("source", "name", "{}"), ("trials", "n_trials", "{}"), ("trials", "trials", "{}"),
              ("all inserted", "all_inserted", "{}")],
    "filter": [("pose err", "pos_err_mm_rms", "{:.3f} mm"), ("rot err", "rot_err_deg_rms", "{:.3f} deg"),
               ("frames filled", "frames_filled", "{}")],
    "regressor": [("method", "name", "{}"), ("K", "n_components", "{}"),
                  ("mean vs demos", "rmse_vs_demos.pos_mm", "{:.2f} mm")],
    "placement": [("base x", "best.x", "{:+.2f} m"), ("base y", "best.y", "{:+.2f} m"),
                  ("score", "best_score", "{:.4f}"), ("track err", "tracking_err_mm_max", "{:.3f} mm")],
    "calibration": [("method", "method", "{}"), ("dq err max", "dq_error_max_deg", "{:.3f} deg"),
                    ("base err", "base_error_mm", "{:.2f} mm")],
    "replay": [("success", "success_rate", "{:.0%}"), ("95% CI", "ci95", "[{0[0]:.2f}, {0[1]:.2f}]"),
               ("torque rmse z", "haptic_mismatch.torque_rmse_Nm.z", "{:.3f} N*m")],
}


def _get(d: Any, dotted: str) -> Any:
    for part in dotted.split("."):
        if not isinstance(d, dict) or part not in d:
            return None
        d = d[part]
    return d


def headline_rows(summary: dict) -> list[tuple[str, str, str]]:
    """(stage, seconds, "label value, ...") per stage that ran."""
    rows = []
    for stage, info in summary.get("stages", {}).items():
        parts = []
        for label, key, fmt in HEADLINES.get(stage, []):
            v = _get(summary.get(stage, {}), key)
            if v is not None:
                try:
                    parts.append(f"{label} {fmt.format(v)}")
                except (TypeError, ValueError, IndexError):
                    parts.append(f"{label} {v}")
        secs = info.get("seconds")
        t = "-" if secs is None else f"{secs:.2f} s" + (" (cached)" if info.get("cached") else "")
        rows.append((stage, t, ", ".join(parts)))
    return rows


def format_table(summary: dict) -> str:
    rows = [("stage", "time", "result")] + headline_rows(summary)
    w0 = max(len(r[0]) for r in rows)
    w1 = max(len(r[1]) for r in rows)
    lines = [f"{a:<{w0}}  {b:<{w1}}  {c}" for a, b, c in rows]
    lines.insert(1, "-" * max(len(line) for line in lines))
    return "\n".join(lines)


def write_report(run_dir: Path, summary: dict, config: dict, figures: list[str], formats=("md", "html")) -> list[Path]:
    run_dir = Path(run_dir)
    table = format_table(summary)
    cfg_yaml = yaml.safe_dump(config, sort_keys=False)
    out = []
    if "md" in formats:
        md = ["# lfd run report", "", f"Run directory: `{run_dir}`  ", f"Config hash: `{summary.get('config_hash')}`", "",
              "## Results", "", "```", table, "```", ""] + notes_md(summary) + ["## Figures", ""]
        md += [f"### {Path(f).stem.replace('_', ' ')}\n\n![{Path(f).stem}]({f})\n" for f in figures] or ["(no figures)"]
        md += ["", "## Config", "", "```yaml", cfg_yaml.rstrip(), "```", "",
               "## summary.json", "", "```json", json.dumps(summary, indent=1, default=str)[:20000], "```", ""]
        p = run_dir / "report.md"
        p.write_text("\n".join(md))
        out.append(p)
    if "html" in formats:
        figs = "\n".join(f'<figure><img src="{html.escape(f)}" style="max-width:100%"><figcaption>{html.escape(f)}</figcaption></figure>'
                         for f in figures) or "<p>(no figures)</p>"
        notes = "".join(f"<h2>{html.escape(line[3:])}</h2>" if line.startswith("## ") else f"<p>{html.escape(line)}</p>"
                        for line in notes_md(summary) if line)
        page = f"""<!doctype html><html><head><meta charset="utf-8"><title>lfd run report</title>
<style>body{{font-family:sans-serif;max-width:1100px;margin:auto}} pre{{background:#f4f4f4;padding:8px;overflow:auto}}</style>
</head><body><h1>lfd run report</h1><p>Run directory <code>{html.escape(str(run_dir))}</code>, config hash
<code>{html.escape(str(summary.get('config_hash')))}</code></p>
<h2>Results</h2><pre>{html.escape(table)}</pre>{notes}<h2>Figures</h2>{figs}
<h2>Config</h2><pre>{html.escape(cfg_yaml)}</pre></body></html>"""
        p = run_dir / "report.html"
        p.write_text(page)
        out.append(p)
    return out
