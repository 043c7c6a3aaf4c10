"""A walled hole with a 45-degree lead-in, from box primitives (meshes collide as their convex hulls):
one wall per side of a regular polygon, so a square receptacle and a round hole's polygon of facets
are the same construction."""

from __future__ import annotations

import numpy as np

from lfd.world.scene import _RGBA, _box, _quat_axis, _quat_mul, _quat_yaw, _solid


def polygon_sides(n: int) -> list[tuple[str, float]]:
    """(name, angle of the wall's inward normal's opposite, rad) of the n walls of a regular polygon."""
    return [(f"s{k}", 2 * np.pi * k / n) for k in range(n)]


def add_walled_hole(
    body, sides, apothem: float, half_len: float, wall_thickness: float, depth: float, chamfer: float, friction: float
) -> None:
    """Walls whose inner faces lie at ``apothem`` from the body's z axis, one per (name, angle) in
    ``sides``, each ``2 half_len`` long, from z = 0 up to ``depth``; on each inner rim a lead-in plate
    whose top face is the 45-degree plane through (apothem, depth - chamfer) and (apothem + chamfer, depth)."""
    b, wt, H, ch = apothem, wall_thickness, depth, chamfer
    hw = (H - ch) / 2  # wall below the lead-in
    for name, ang in sides:
        ca, sa = np.cos(ang), np.sin(ang)
        rot = np.array([[ca, -sa, 0], [sa, ca, 0], [0, 0, 1]])
        q_wall = _quat_yaw(ang)
        p = rot @ np.array([b + wt / 2, 0.0, hw])  # main wall (inner face at x = b in the wall's own frame)
        _solid(_box(body, f"rec_wall_{name}", p, [wt / 2, half_len, hw], q_wall), friction, _RGBA["receptacle"])
        if ch > 0:
            # flat rim outside the lead-in, up to the full wall height
            p = rot @ np.array([b + ch + (wt - ch) / 2, 0.0, H - ch / 2])
            _solid(
                _box(body, f"rec_rim_{name}", p, [(wt - ch) / 2, half_len, ch / 2], q_wall),
                friction,
                _RGBA["receptacle"],
            )
            tp = ch  # plate thickness, reaching into the wall (outward and down)
            n = np.array([-1.0, 0.0, 1.0]) / np.sqrt(2)
            mid = np.array([b + ch / 2, 0.0, H - ch / 2])
            p = rot @ (mid - n * tp / 2)
            # plate frame: z along n (rotation about y by -45 deg), then the wall's yaw
            q = _quat_mul(q_wall, _quat_axis("y", -np.pi / 4))
            _solid(
                _box(body, f"rec_chamfer_{name}", p, [ch * np.sqrt(2) / 2, half_len, tp / 2], q),
                friction,
                _RGBA["chamfer"],
            )
