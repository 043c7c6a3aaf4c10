"""The scene figure's camera frames every body (the whole gripper too). (The panel labels are seen in the
rendered figure only, ~15 s of software GL: not in the suite.)"""

from __future__ import annotations

import numpy as np
import pytest


@pytest.fixture(scope="module")
def world():
    from lfd.synth.params import SyntheticParams
    from lfd.synth.simulate import SynthWorld
    from lfd.world.markers import resolve_layout
    from lfd.world.task import TaskConfig

    return SynthWorld(TaskConfig(), resolve_layout(None), SyntheticParams(duration=8.0))


def test_every_body_is_inside_the_view(world):
    import mujoco

    from lfd.synth.render import _framing, framed_geoms

    m = world.model
    d = mujoco.MjData(m)
    qpos = np.stack([m.qpos0, m.qpos0])
    lookat, distance, az, el = _framing(m, d, qpos)
    a, e = np.radians(az), np.radians(el)
    forward = np.array([np.cos(e) * np.cos(a), np.cos(e) * np.sin(a), np.sin(e)])
    eye = lookat - distance * forward
    half = np.radians(m.vis.global_.fovy) / 2
    for q in qpos:
        d.qpos[:] = q
        mujoco.mj_forward(m, d)
        for g in framed_geoms(m):
            v = d.geom_xpos[g] - eye
            dist = np.linalg.norm(v)
            # the whole bounding sphere within the vertical half-angle (the narrower one at 4:3)
            angle = np.arccos(np.clip(v @ forward / dist, -1, 1)) + np.arcsin(min(1.0, m.geom_rbound[g] / dist))
            assert angle <= half + 1e-9, (m.geom(g).name, np.degrees(angle), np.degrees(half))
