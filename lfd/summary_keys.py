"""The summary.json and config keys that were renamed, and the upgrade of a summary (or a run's saved
config) written before: every reader of finished runs (``lfd-aggregate``, ``lfd.studies.*``) reads an old
file under today's names, while a user's old config key is refused in one line naming the new one.

lfd once called the held part "box" and the fixed part "receptacle" in its keys and contact labels
(issue 29: a task's parts have the task's names, the keys the generic ones). A rename is one more entry
of ``RENAMED`` (summary keys) or ``CONFIG_RENAMED`` (config keys): old dotted key -> new, the two
differing in their last name only; ``*`` in a key stands for each element of a list. A value that was
renamed (the perception labels, a grouping key of lfd.studies.generalisation) is one entry of
``VALUES_RENAMED``: dotted key (today's name) -> {old value: new value}.
"""

from __future__ import annotations

import copy

# the contact pair labels of lfd.sim.contacts (keys of every ``penetration_by_pair_mm``)
CONTACT_LABELS: dict[str, str] = {
    "box-receptacle": "held-fixed",
    "box-table": "held-table",
    "pad-box": "pad-held",
    "gripper-box": "gripper-held",
    "gripper-receptacle": "gripper-fixed",
}

CONFIG_RENAMED: dict[str, str] = {
    "replay.box_nominal": "replay.held_nominal",
    "replay.situations.box_mm": "replay.situations.held_mm",
    "replay.situations.box_yaw_deg": "replay.situations.held_yaw_deg",
    "replay.situations.receptacle_mm": "replay.situations.fixed_mm",
    "replay.situations.receptacle_yaw_deg": "replay.situations.fixed_yaw_deg",
}

RENAMED: dict[str, str] = {
    "analysis.seating_bias.box_bias": "analysis.seating_bias.held_bias",
    "analysis.seating_bias.demos_box": "analysis.seating_bias.demos_held",
    "analysis.per_trial.landing_box_x_mm": "analysis.per_trial.landing_held_x_mm",
    "analysis.per_trial.landing_box_y_mm": "analysis.per_trial.landing_held_y_mm",
    **CONFIG_RENAMED,  # replay.box_nominal (where the part started) and the situations' config copy
    "replay.situations.trials.*.box_mm": "replay.situations.trials.*.held_mm",
    "replay.situations.trials.*.box_yaw_deg": "replay.situations.trials.*.held_yaw_deg",
    "replay.situations.trials.*.receptacle_mm": "replay.situations.trials.*.fixed_mm",
    "replay.situations.trials.*.receptacle_yaw_deg": "replay.situations.trials.*.fixed_yaw_deg",
    "replay.situations.trials.*.box_obs_err_mm": "replay.situations.trials.*.held_obs_err_mm",
    "replay.situations.trials.*.box_obs_err_deg": "replay.situations.trials.*.held_obs_err_deg",
    "replay.situations.box_obs_err_mm_mean": "replay.situations.held_obs_err_mm_mean",
    "replay.trials.*.gripper_touched_receptacle": "replay.trials.*.gripper_touched_fixed",
    "replay.gripper_touched_receptacle_trials": "replay.gripper_touched_fixed_trials",
    **{
        f"replay.displacement.demonstrated.box_{k}": f"replay.displacement.demonstrated.held_{k}"
        for k in ("offset_mm", "deg", "spread_mm", "spread_deg")
    },
    **{
        f"{where}.perception.{old}": f"{where}.perception.{new}"
        for where in ("replay", "replay.situations")
        for old, new in (("box", "held"), ("receptacle", "fixed"))
    },
    **{
        f"{where}.{old}": f"{where}.{new}"
        for where in (
            "replay.penetration_by_pair_mm",
            "replay.trials.*.penetration_by_pair_mm",
            "demos.penetration_by_pair_mm",
        )
        for old, new in CONTACT_LABELS.items()
    },
}


# what the robot saw and did with it (lfd.sim.situations.observes: "label", a table's cell and the
# generalisation study's grouping key; "reference"), in the words of the held part
_SEEN = {
    "box + displacement": "held part + displacement",
    "box, not the displacement": "held part, not the displacement",
}
_USES = {"uses it": "uses it", "does not use the box": "does not use the held part"}
_LABELS = {f"{a}; {b}": f"{c}; {d}" for a, c in _SEEN.items() for b, d in _USES.items()}
_REFERENCES = {
    "moved rigidly by the observed box's offset from the box the plan grasps, until the grasp": (
        "moved rigidly by the observed held part's offset from where the plan grasps it, until the grasp"
    ),
    "fixed in {R} (does not use the box); re-solved at the observed base": (
        "fixed in {R} (does not use the held part); re-solved at the observed base"
    ),
}
VALUES_RENAMED: dict[str, dict[str, str]] = {
    f"{where}.perception.{key}": values
    for where in ("replay", "replay.situations")
    for key, values in (("label", _LABELS), ("reference", _REFERENCES))
}


def _match(parts: list[str], old: list[str]) -> bool:
    return len(parts) >= len(old) and all(o in ("*", p) for o, p in zip(old, parts))


def current_key(dotted: str, renamed: dict[str, str] = RENAMED) -> str:
    """Today's name of a dotted key (one below a renamed key too: ``...box_bias.y_mm`` -> ``...held_bias.y_mm``)."""
    parts = dotted.split(".")
    for old, new in renamed.items():
        o = old.split(".")
        if _match(parts, o):
            return ".".join([*parts[: len(o) - 1], new.split(".")[-1], *parts[len(o) :]])
    return dotted


def _places(d, parts: list[str]):
    """(parent dict, key) of each place in ``d`` the dotted path ``parts`` names (``*``: each list element)."""
    head, *rest = parts
    if not rest:
        if isinstance(d, dict) and head in d:
            yield d, head
        return
    if head == "*":
        kids = d if isinstance(d, list) else []
    else:
        kids = [d[head]] if isinstance(d, dict) and head in d else []
    for kid in kids:
        yield from _places(kid, rest)


def _old_values(d, values: dict[str, dict[str, str]]):
    """(parent dict, key, new value) of each renamed value in ``d`` (keys as today's)."""
    for dotted, table in values.items():
        for parent, key in _places(d, dotted.split(".")):
            v = parent[key]
            if isinstance(v, str) and v in table:
                yield parent, key, table[v]


def upgrade(summary: dict, renamed: dict[str, str] = RENAMED) -> dict:
    """``summary`` under today's keys: a copy with each old key moved to its new name (where both are
    there, the new one stays), and each renamed value (``VALUES_RENAMED``) given today's words; the summary
    itself when it has neither. ``renamed=CONFIG_RENAMED`` upgrades a run's saved config (a stage manifest's
    ``config``: its values stay)."""
    values = VALUES_RENAMED if renamed is RENAMED else {}
    if not any(next(_places(summary, old.split(".")), None) for old in renamed) and not next(
        _old_values(summary, values), None
    ):
        return summary
    out = copy.deepcopy(summary)
    for old, new in renamed.items():
        new_key = new.split(".")[-1]
        for parent, key in list(_places(out, old.split("."))):
            if new_key in parent:
                del parent[key]
            else:  # renamed in its place: a table's columns keep their order
                items = list(parent.items())
                parent.clear()
                parent.update((new_key if k == key else k, v) for k, v in items)
    for parent, key, new in list(_old_values(out, values)):
        parent[key] = new
    return out


def renamed_config_key(raw: dict, prefix: str = "") -> str | None:
    """The line refusing the first renamed config key given in ``raw`` (a composed config, or the section
    ``prefix`` names, e.g. "replay"); None when it has none. A user's old key is refused rather than mapped:
    a config means one thing under one name."""
    for old, new in CONFIG_RENAMED.items():
        if prefix and not old.startswith(prefix + "."):
            continue
        if next(_places(raw, old.split(".")[len(prefix.split(".")) if prefix else 0 :]), None):
            return f"{old} was renamed {new} (issue 29)"
    return None
