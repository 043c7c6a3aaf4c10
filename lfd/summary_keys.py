"""The summary.json keys that were renamed, and the upgrade of a summary written before: every reader of
finished runs (``lfd-aggregate``, ``lfd.studies.*``) reads an old file under today's names.

The analysis once called the held part "box" in its keys (issue 29: a task's parts have the task's
names, the keys the generic ones). A rename is one more entry of ``RENAMED``: old dotted key -> new.
"""

from __future__ import annotations

import copy

RENAMED: dict[str, str] = {
    "analysis.seating_bias.box_bias": "analysis.seating_bias.held_bias",
    "analysis.seating_bias.demos_box": "analysis.seating_bias.demos_held",
    "analysis.per_trial.landing_box_x_mm": "analysis.per_trial.landing_held_x_mm",
    "analysis.per_trial.landing_box_y_mm": "analysis.per_trial.landing_held_y_mm",
}


def current_key(dotted: str) -> str:
    """Today's name of a dotted key (one below a renamed key too: ``...box_bias.y_mm`` -> ``...held_bias.y_mm``)."""
    for old, new in RENAMED.items():
        if dotted == old or dotted.startswith(old + "."):
            return new + dotted[len(old) :]
    return dotted


def _parent(d: dict, dotted: str) -> tuple[dict | None, str]:
    *where, key = dotted.split(".")
    for part in where:
        d = d.get(part) if isinstance(d, dict) else None
    return (d if isinstance(d, dict) else None), key


def upgrade(summary: dict) -> dict:
    """``summary`` under today's keys: a copy with each old key moved to its new name (where both are
    there, the new one stays); the summary itself when it has no old key."""
    if not any(key in (p or {}) for p, key in (_parent(summary, old) for old in RENAMED)):
        return summary
    out = copy.deepcopy(summary)
    for old, new in RENAMED.items():
        parent, key = _parent(out, old)
        if parent is not None and key in parent:
            value = parent.pop(key)
            into, new_key = _parent(out, new)
            if into is not None:
                into.setdefault(new_key, value)
    return out
