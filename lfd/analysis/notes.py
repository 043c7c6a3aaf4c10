"""The report's notes: every stage's ``warnings`` and the demonstrations' coverage, as markdown lines."""

from __future__ import annotations


def warnings_of(summary: dict) -> list[str]:
    """``"<stage>: <warning>"`` for every warning in the stages' summary sections, in stage order."""
    out = []
    for stage in summary.get("stages", {}):
        sec = summary.get(stage)
        for w in (sec.get("warnings") or []) if isinstance(sec, dict) else []:
            out.append(f"{stage}: {w}")
    return out


def coverage_text(summary: dict) -> str | None:
    cov = (summary.get("regressor") or {}).get("coverage") if isinstance(summary.get("regressor"), dict) else None
    if not isinstance(cov, dict):
        return None
    s = (
        f"{cov['n_trials']} trials; at least {cov['min_count']} observe the gripper at every reference time "
        f"(required {cov['min_trials_observed']}); {100 * cov['observed_fraction']:.1f}% of trial-times observed"
    )
    if cov.get("spans_not_all_observed"):
        s += "; not all trials observe: " + ", ".join(f"{a:.2f}-{b:.2f} s" for a, b in cov["spans_not_all_observed"])
    if cov.get("excluded_s"):
        s += f"; the last {cov['excluded_s']:.2f} s excluded (observed by too few trials)"
    return s


def notes_md(summary: dict) -> list[str]:
    """The report's "Warnings" and "Coverage" sections (empty when neither applies)."""
    md = []
    warns = warnings_of(summary)
    if warns:
        md += ["## Warnings", ""] + [f"- {w}" for w in warns] + [""]
    cov = coverage_text(summary)
    if cov:
        md += ["## Coverage", "", cov, ""]
    return md
