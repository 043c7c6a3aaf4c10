"""The replay's outcome statistics from one per-trial table, so that one run and a pool of runs
(``lfd-aggregate``: the seeds of a configuration) are summarised by the same code.

The table (``per_trial`` in the analysis summary) is a dict of equal-length lists, None for a
missing value: ``success``, the displacement ``dx_mm``, ``dy_mm``, ``dyaw_deg`` and its sweep block
``axis`` (``lfd.sim.displacement``; None for random displacements), the in-hand offset ``hand_x_mm``,
``hand_y_mm``, ``hand_yaw_deg`` (``lfd.analysis.seating``), the final box position ``final_x_mm``,
``final_y_mm``, and the signature columns of ``lfd.analysis.signatures``.
"""

from __future__ import annotations

import numpy as np

from lfd.analysis.attribution import attribution, success_by_level
from lfd.analysis.bootstrap import bootstrap_ci
from lfd.analysis.signatures import landing_statistics, tau_z_statistics

DISPLACEMENT = ("dx_mm", "dy_mm", "dyaw_deg")
IN_HAND = ("hand_x_mm", "hand_y_mm", "hand_yaw_deg")


def column(table: dict, key: str) -> np.ndarray | None:
    """A numeric column as floats (None -> NaN), or None when the table lacks it or it is all None."""
    v = table.get(key)
    if v is None or all(x is None for x in v):
        return None
    return np.array([np.nan if x is None else x for x in v], float)


def to_table(cols: dict) -> dict:
    """Arrays -> JSON-ready lists (NaN -> None); a None column stays None."""
    out = {}
    for k, v in cols.items():
        if v is None:
            out[k] = None
        elif isinstance(v, np.ndarray) and v.dtype.kind == "f":
            out[k] = [None if not np.isfinite(x) else float(x) for x in v.tolist()]
        elif isinstance(v, np.ndarray):
            out[k] = v.tolist()
        else:
            out[k] = list(v)
    return out


def concat_tables(tables: list[dict]) -> dict:
    """Trials of several tables, one after the other; a column missing in one is None there."""
    keys = list(dict.fromkeys(k for t in tables for k in t))
    out = {}
    for k in keys:
        vals = []
        for t in tables:
            n = len(t.get("success") or [])
            vals += list(t[k]) if t.get(k) is not None else [None] * n
        out[k] = vals
    return out


def displacement_levels(table: dict, scales: dict | None = None) -> dict:
    """Success vs displacement per axis. A sweep (``axis`` set): each axis block's trials by its value
    (``xyz``: by the fraction of the scale all three moved); random: quantile bins of each component
    over every trial and, as ``combined``, of the radius in units of the scales (sigma for normal)."""
    s = np.asarray(table["success"], bool)
    axis = table.get("axis")
    out: dict = {"mode": "sweep" if axis and any(a is not None for a in axis) else "random"}
    names = {"x": "dx_mm", "y": "dy_mm", "yaw": "dyaw_deg"}
    if out["mode"] == "sweep":
        axis = np.array([str(a) for a in axis])
        for a, key in names.items():
            m = axis == a
            out[a] = success_by_level(column(table, key)[m], s[m])
        m = axis == "xyz"
        ref = scales or {}
        frac = column(table, "dx_mm")[m] / ref["dx_mm"] if ref.get("dx_mm") else column(table, "dx_mm")[m]
        out["combined"] = success_by_level(np.round(frac, 6), s[m])
        out["combined_unit"] = "fraction of the scale, all three axes at once" if ref.get("dx_mm") else "dx_mm"
        return out
    for a, key in names.items():
        out[a] = success_by_level(column(table, key), s)
    if scales and all(scales.get(k) for k in DISPLACEMENT):
        r = np.sqrt(sum((column(table, k) / scales[k]) ** 2 for k in DISPLACEMENT))
        out["combined"] = success_by_level(r, s)
        out["combined_unit"] = "radius in units of the scales (dx, dy, dyaw together)"
    return out


def outcome_statistics(table: dict, scales: dict | None = None, windows: dict | None = None) -> dict:
    """Every outcome statistic of the table: success vs displacement, the attribution, the final box
    position, the tau_z and landing signatures (``windows``: {"twist", "landing"} for the record)."""
    s = np.asarray(table["success"], bool)
    windows = windows or {}
    comps = {k: column(table, k) for k in (*DISPLACEMENT, *IN_HAND)}
    comps = {k: v for k, v in comps.items() if v is not None}
    cols = {k: column(table, k) for k in table if k not in ("success", "axis")}
    final = {}
    for k in ("final_x_mm", "final_y_mm"):
        v = cols.get(k)
        if v is not None:
            final[k] = {"all": bootstrap_ci(v), "seated": bootstrap_ci(v[s]), "not_seated": bootstrap_ci(v[~s])}
    return {
        "n_trials": int(len(s)),
        "successes": int(s.sum()),
        "success_vs_displacement": displacement_levels(table, scales),
        "attribution": attribution(comps, s),
        "final_position": final,
        "tau_z": tau_z_statistics(cols, s, windows.get("twist")),
        "landing": landing_statistics(cols, s, windows.get("landing")),
    }
