"""Contact penetration per pair type: how far the soft contacts let solids sink into each other.

MuJoCo's contacts are soft: a contact carrying force f sinks by a depth that grows with f and with
the solver's softness. With 1 mm of clearance, a box that sinks 0.5 mm into a wall is a different
task, so the deepest penetration of every kind of pair is measured and reported.

    cls = geom_classes(m, gripper_geoms)         # class of every geom
    track = PenetrationTracker(cls)
    track.update(d)                               # after a step: deepest penetration so far, per pair
    track.max_mm()                                # {"held-fixed": 0.07, "pad-held": 0.31, ...}
    track.touch_steps()                           # {"gripper-fixed": 0, ...}: steps with such a contact

The F/T sensor under the fixed part reads everything that touches it: a finger on its rim adds its
push to the held part's. ``gripper-fixed`` contacts are counted per trial so that a trial whose
wrench is not the held part's alone is reported as such.
"""

from __future__ import annotations

import numpy as np

# classes by the scene's body names (lfd.world.scene: "box" and "receptacle" for every task's held and
# fixed part); the labels are generic pair types whatever a task calls its parts
CLASSES = ("table", "fixed", "held", "pad", "gripper", "arm")
# pair types reported (unordered class pairs -> label); pairs not listed count as "other"
PAIRS = {
    ("held", "fixed"): "held-fixed",
    ("held", "table"): "held-table",
    ("held", "pad"): "pad-held",
    ("held", "gripper"): "gripper-held",
    ("pad", "fixed"): "gripper-fixed",
    ("gripper", "fixed"): "gripper-fixed",
    ("pad", "table"): "gripper-table",
    ("gripper", "table"): "gripper-table",
    ("arm", "table"): "arm-environment",
    ("arm", "fixed"): "arm-environment",
    ("arm", "held"): "arm-environment",
}
LABELS = tuple(dict.fromkeys(PAIRS.values())) + ("other",)


def geom_classes(m, gripper_geoms, arm_prefix: str = "robot/") -> np.ndarray:
    """(ngeom,) index into CLASSES of every geom of a compiled replay (or demo) model."""
    import mujoco

    grip = set(np.asarray(gripper_geoms, int).tolist())
    out = np.zeros(m.ngeom, np.int64)
    for g in range(m.ngeom):
        body = mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_BODY, int(m.geom_bodyid[g])) or ""
        name = mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_GEOM, g) or ""
        if g in grip:
            c = "pad" if "_pad" in name else "gripper"
        elif body == "box":
            c = "held"
        elif body == "receptacle":
            c = "fixed"
        elif body.startswith(arm_prefix):
            c = "arm"
        else:
            c = "table"  # floor, table and anything else static
        out[g] = CLASSES.index(c)
    return out


def pair_table() -> np.ndarray:
    """(n_classes, n_classes) -> index into LABELS."""
    n = len(CLASSES)
    tab = np.full((n, n), len(LABELS) - 1, np.int64)
    for (a, b), lab in PAIRS.items():
        i, j = CLASSES.index(a), CLASSES.index(b)
        tab[i, j] = tab[j, i] = LABELS.index(lab)
    return tab


class PenetrationTracker:
    """Deepest penetration (m, >= 0) seen per pair type over the calls to :meth:`update` (after every
    physics step: a few microseconds, a plain loop over the handful of contacts)."""

    def __init__(self, classes: np.ndarray):
        cls = np.asarray(classes, np.int64)
        self.label = pair_table()[cls[:, None], cls[None, :]].tolist()  # geom x geom -> label index
        self.depth = [0.0] * len(LABELS)
        self.steps = [0] * len(LABELS)

    def update(self, d) -> None:
        if not d.ncon:
            return
        con = d.contact
        depth, label = self.depth, self.label
        seen = set()
        for g1, g2, dist in zip(con.geom1.tolist(), con.geom2.tolist(), con.dist.tolist()):
            k = label[g1][g2]
            seen.add(k)
            if -dist > depth[k]:
                depth[k] = -dist
        for k in seen:
            self.steps[k] += 1

    def touch_steps(self) -> dict[str, int]:
        """Physics steps on which a pair type had at least one contact."""
        return {lab: int(self.steps[i]) for i, lab in enumerate(LABELS)}

    def max_mm(self) -> dict[str, float]:
        return {lab: float(self.depth[i] * 1e3) for i, lab in enumerate(LABELS)}
