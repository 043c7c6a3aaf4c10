"""The end of a run: the self-contained report (the compact terminal table is ``lfd.summary_table``).

The report (``report.md`` and ``report.html``) shows every figure the stages wrote, each with a
title and caption (``FIGURES``), and the exact validated config, so a run directory explains
itself.  ``report.html`` is one self-contained file: the PNGs are embedded as data URIs (with alt
text), each figure links its PDF twin beside it, and the markdown sections (notes, "What decides
success", "Haptic signatures") are rendered to HTML headings, lists and tables by Python-Markdown,
from the same lines as report.md.
"""

from __future__ import annotations

import base64
import html
import json
from pathlib import Path
from typing import Literal

import markdown
import yaml
from pydantic import Field

from lfd.analysis.notes import notes_md
from lfd.analysis.outcomes_md import section_md
from lfd.registry import Params, register_section
from lfd.safe_io import inside, write_text
from lfd.summary_table import format_table


class AnalysisConfig(Params):
    report: bool = Field(True, description="write report.md and report.html into the run directory")
    formats: list[Literal["md", "html"]] = ["md", "html"]


register_section("analysis", AnalysisConfig)

# What each figure shows, for its caption and its alt text: (file stem or stem prefix, title, caption);
# {held} and {fixed} are the task's names of its parts (task.held_name, fixed_name: "box", "receptacle").
FIGURES: list[tuple[str, str, str]] = [
    (
        "demos_scene",
        "Scene",
        "Offscreen render of trial 0 of the synthetic demonstrations, (a) carrying the {held} and "
        "(b) twisting it in the {fixed} (or settling it): {fixed} (blue), {held} (orange), "
        "the whole gripper in view.",
    ),
    (
        "demos_trial_",
        "Synthetic demonstration of trial",
        "Marker heights in {W}, finger distance against the ground truth, and "
        "the force and torque on the {fixed} {R} over one trial; shaded bands mark alternate task phases.",
    ),
    (
        "filter_pose_",
        "Filtered pose of",
        "Filtered gripper position, rotation from the mean rotation and finger distance "
        "in {R}; ground truth (wide grey) under the estimate; shaded: frames filled over gaps or invalid.",
    ),
    (
        "filter_residuals",
        "Pose-fit residuals",
        "Per trial: RMS residual of the rigid-body marker fit and the number of gripper markers used in each frame.",
    ),
    (
        "filter_gaps",
        "Gaps per trial",
        "Frames fitted from markers, frames filled over a gap, and invalid frames, per trial.",
    ),
    (
        "regressor_dims",
        "Regression",
        "Every dimension of the reference over time: demonstrations (grey), the "
        "regressed mean with its ±2σ band (blue) and, for a GMM, its components as 2σ ellipses (orange outlines).",
    ),
    (
        "regressor_wrench",
        "Demonstration wrench",
        "Force and torque on {R} of each demonstration on the query times, with their mean and ±2σ band.",
    ),
    (
        "placement_heatmap",
        "Base placement",
        "Time-averaged manipulability over the grid of robot base positions in "
        "{R}, the reasons cells were rejected, the reference path, and the chosen base (star) with its heading "
        "(arrow: the direction of the base's x axis, the yaw the optimiser chose).",
    ),
    (
        "placement_q",
        "Joint solution",
        "Joint angles and velocities at the chosen base against their limits (dashed); "
        "the continuous joints (1, 3, 5, 7 of the Gen3) turn without a position limit and are scaled to their motion.",
    ),
    (
        "placement_manipulability",
        "Manipulability",
        "Manipulability along the task at the chosen base, with the placement cost and without it.",
    ),
    (
        "placement_tracking",
        "Tracking error",
        "Position error [mm] and rotation error [deg] of the joint solution at "
        "the chosen base, each against the feasibility bound of the base optimiser (dotted).",
    ),
    (
        "replay_displacement",
        "Replay displacements",
        "Start offset of the {held} in each replay trial, seated (blue circles) or not (vermillion crosses).",
    ),
    (
        "replay_wrench",
        "Replay wrench",
        "Wrench on {R} in every replay, by outcome (seated: blue, solid; not seated: "
        "vermillion, dashed), against the demonstration mean (black) and its ±2σ band (yellow, dotted edges).",
    ),
    ("replay_frames", "Replay frames", "Offscreen frames of the first replay trial."),
    (
        "replay_adaptation_path",
        "Correction path",
        "The online adaptation's correction of the tool in the "
        "{fixed}'s plane over each trial, from no correction (+) to its end, by outcome (seated: blue, solid; not "
        "seated: vermillion, dashed), with the policy's events "
        "marked where they happened; dotted: the hole's clearance.",
    ),
]


def figure_text(path: str, parts: tuple[str, str] = ("held part", "fixed part")) -> tuple[str, str]:
    """(title, caption) of a figure file, from ``FIGURES``, with the task's names of its ``parts`` (held,
    fixed); an unknown figure is named by its file."""
    stem = Path(path).stem
    for prefix, title, caption in FIGURES:
        if stem == prefix or (prefix.endswith("_") and stem.startswith(prefix)):
            suffix = stem[len(prefix) :].replace("_", " ")
            caption = caption.replace("{held}", parts[0]).replace("{fixed}", parts[1])
            return (f"{title} {suffix}" if suffix else title), caption
    return stem.replace("_", " "), f"Figure {Path(path).name}."


def _data_uri(path: Path) -> str:
    kind = {".png": "image/png", ".svg": "image/svg+xml", ".jpg": "image/jpeg", ".jpeg": "image/jpeg"}
    return f"data:{kind.get(path.suffix.lower(), 'image/png')};base64," + base64.b64encode(path.read_bytes()).decode()


def _html_figure(run_dir: Path, f: str, n: int, parts: tuple[str, str]) -> str:
    title, caption = figure_text(f, parts)
    p = inside(run_dir, f, "figure")
    twin = p.with_suffix(".pdf")
    link = f' <a href="{html.escape(twin.relative_to(run_dir).as_posix())}">PDF</a>' if twin.is_file() else ""
    return (
        f'<figure id="fig-{n}"><img src="{_data_uri(p)}" alt="{html.escape(title + ". " + caption)}" '
        f'data-file="{html.escape(f)}"><figcaption><b>Figure {n}. {html.escape(title)}.</b> '
        f'{html.escape(caption)} <span class="file">({html.escape(Path(f).name)}{link})</span></figcaption></figure>'
    )


def markdown_html(lines: list[str]) -> str:
    """Markdown lines -> HTML (headings, lists, pipe tables). The text is escaped first: a name in it
    (a plugin's, a warning's) is shown, never run as HTML; ``*`` in units (N*m) is not emphasis."""
    text = html.escape("\n".join(lines), quote=False).replace("*", "\\*")
    return markdown.markdown(text, extensions=["tables"], output_format="html")


def write_report(
    run_dir: Path,
    summary: dict,
    config: dict,
    figures: list[str],
    formats=("md", "html"),
    parts: tuple[str, str] = ("held part", "fixed part"),
) -> list[Path]:
    """report.md / report.html; ``parts``: what the figures call the held and the fixed part (the task's names)."""
    run_dir = Path(run_dir)
    table = format_table(summary)
    cfg_yaml = yaml.safe_dump(config, sort_keys=False)
    summary_json = json.dumps(summary, indent=1, default=str)[:20000]
    out = []
    if "md" in formats:
        md = (
            [
                "# lfd run report",
                "",
                f"Run directory: `{run_dir}`  ",
                f"Config hash: `{summary.get('config_hash')}`",
                "",
                "## Results",
                "",
                "```",
                table,
                "```",
                "",
            ]
            + notes_md(summary)
            + section_md(summary.get("analysis") or {}, parts)
            + ["## Figures", ""]
        )
        texts = [(n, f, *figure_text(f, parts)) for n, f in enumerate(figures, 1)]
        md += [f"### Figure {n}. {title}\n\n![{title}]({f})\n\n{caption}\n" for n, f, title, caption in texts] or [
            "(no figures)"
        ]
        md += [
            "",
            "## Config",
            "",
            "```yaml",
            cfg_yaml.rstrip(),
            "```",
            "",
            "## summary.json",
            "",
            "```json",
            summary_json,
            "```",
            "",
        ]
        out.append(write_text(run_dir, "report.md", "\n".join(md)))
    if "html" in formats:
        # every image is embedded (a data URI): the page is one file that can be mailed or archived
        figs = "\n".join(_html_figure(run_dir, f, n, parts) for n, f in enumerate(figures, 1)) or "<p>(no figures)</p>"
        notes = markdown_html(notes_md(summary) + section_md(summary.get("analysis") or {}, parts))
        page = f"""<!doctype html><html><head><meta charset="utf-8"><title>lfd run report</title>
<style>body{{font-family:sans-serif;max-width:1100px;margin:auto;padding:0 12px}}
pre{{background:#f4f4f4;padding:8px;overflow:auto}}
table{{border-collapse:collapse;margin:8px 0;font-size:0.85em;display:block;overflow-x:auto}}
th,td{{border:1px solid #ccc;padding:3px 6px;text-align:left;vertical-align:top}} th{{background:#f4f4f4}}
figure{{margin:24px 0}} img{{max-width:100%;height:auto}}
figcaption{{font-size:0.9em;color:#333;margin-top:4px}} .file{{color:#666}}</style>
</head><body><h1>lfd run report</h1><p>Run directory <code>{html.escape(str(run_dir))}</code>, config hash
<code>{html.escape(str(summary.get("config_hash")))}</code></p>
<h2>Results</h2><pre>{html.escape(table)}</pre>{notes}<h2>Figures</h2>{figs}
<h2>Config</h2><pre>{html.escape(cfg_yaml)}</pre>
<h2>summary.json</h2><details><summary>every number of the run (as in report.md)</summary>
<pre>{html.escape(summary_json, quote=False)}</pre></details></body></html>"""
        out.append(write_text(run_dir, "report.html", page))
    return out
