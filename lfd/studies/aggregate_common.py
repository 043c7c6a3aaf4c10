"""Small helpers shared by the multirun aggregation (``lfd.studies.aggregate`` and its paired and pooled
tables): dotted look-ups in a summary, seed-like override keys, the Student-t interval, and the escaping
and formatting of markdown table cells.
"""

from __future__ import annotations

import math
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


MIN_T_N = 3  # below this a t interval says next to nothing (t_0.975 = 12.7 at n = 2): none is given


def supported_interval(
    values: list[float], support: tuple[float, float], level: float = 0.95
) -> tuple[float, float, float, str]:
    """Mean, Student-t interval cut to the quantity's ``support`` (the mean lies there, so the cut keeps
    the coverage) and a note naming the interval; no interval (NaN) with fewer than ``MIN_T_N`` values."""
    if len(values) < MIN_T_N:
        return float(np.mean(values)), float("nan"), float("nan"), f"none below n = {MIN_T_N} jobs"
    m, lo, hi = t_interval(values, level)
    cut = lo < support[0] or hi > support[1]
    lo, hi = max(lo, support[0]), min(hi, support[1])
    span = (
        ("(-inf" if math.isinf(support[0]) else f"[{support[0]:g}")
        + ", "
        + ("inf)" if math.isinf(support[1]) else f"{support[1]:g}]")
    )
    return m, lo, hi, f"t {level:.0%}, n = jobs" + (f", cut to the quantity's range {span}" if cut else "")
