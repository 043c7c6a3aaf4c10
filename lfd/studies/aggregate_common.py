"""Small helpers shared by the multirun aggregation (``lfd.studies.aggregate`` and its paired and pooled
tables): dotted look-ups in a summary, seed-like override keys, the Student-t interval, and the escaping
and formatting of markdown table cells.
"""
from __future__ import annotations

import re

import numpy as np
from scipy import stats


def _get(d, dotted):
    for part in dotted.split("."):
        if not isinstance(d, dict) or part not in d:
            return None
        d = d[part]
    return d


_MD_SPECIAL = re.compile(r"([\\|`*_\[\]<>#])")


def _md(text: str) -> str:
    """A table cell's text with markdown's special characters escaped (a ``|`` would split the cell)."""
    return _MD_SPECIAL.sub(r"\\\1", " ".join(str(text).split()))


def _cell(v) -> str:
    if isinstance(v, float):
        return f"{v:.4g}"
    if isinstance(v, list):
        return "[" + ", ".join(_cell(x) for x in v) + "]"
    return "" if v is None else str(v)


SEED_KEYS = ("seed", "robot_error.seed", "demos.seed", "replay.displacement.seed")


def is_seed(key: str) -> bool:
    """A seed-like override: repetitions of one configuration, pooled rather than told apart."""
    return key in SEED_KEYS or key.endswith(".seed")


def _number(v) -> float | None:
    return float(v) if isinstance(v, (int, float)) and not isinstance(v, bool) else None


def t_interval(values: list[float], level: float = 0.95) -> tuple[float, float, float]:
    """Mean and Student-t interval of ``values``; the interval is NaN with fewer than two values."""
    x = np.asarray(values, float)
    m = float(x.mean())
    if len(x) < 2:
        return m, float("nan"), float("nan")
    half = float(stats.t.ppf(0.5 + level / 2, len(x) - 1) * x.std(ddof=1) / np.sqrt(len(x)))
    return m, m - half, m + half
