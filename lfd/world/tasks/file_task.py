"""Task ``file``: a lab's own parts from an MJCF file (``task=file task.scene=parts.xml task.success=seated``).

The file holds (at least) two bodies and a site, by name: the fixed part (``fixed_body``, with the
site ``site`` = {R}: its F/T sensor frame, origin at the centre of the hole's floor, z up) and the
held part (``held_body``, whose body frame is {B}: the centre of its bottom face, z up). Their
geoms are copied into lfd's scene (the fixed part's expressed in {R}, the held part's in {B}) with
lfd's one contact material (lfd.world.scene: solref, solimp, condim; each geom's own sliding
friction kept); meshes are referenced by their files. A missing body or site is refused in one line
naming it. What lfd reads besides the geometry (where the part starts, the finger width on it, the
hole's depth and clearance ...) is given here, as for the built-ins; the defaults describe the
example shipped as ``builtin:square_peg.xml`` (a 30 mm square peg, 0.5 mm clearance per side).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from pydantic import Field, PrivateAttr, model_validator

from lfd.geometry import matrix_to_quat, quat_to_matrix
from lfd.world.scene import _RGBA, _solid
from lfd.world.task import TaskBase, register_task

ASSETS = Path(__file__).resolve().parent / "assets"
BUILTIN = "builtin:"


def _pose(pos, quat) -> np.ndarray:
    T = np.eye(4)
    T[:3, :3] = quat_to_matrix(np.asarray(quat, float), order="wxyz")
    T[:3, 3] = pos
    return T


class FileTask(TaskBase):
    scene: str = Field(
        "builtin:square_peg.xml",
        description="the MJCF file with the two parts: a path (~ expanded), "
        "or builtin:NAME for a file shipped in lfd/world/tasks/assets (the default: an example)",
    )
    fixed_body: str = Field("fixed", description="the fixed part's body in the file")
    held_body: str = Field("held", description="the held part's body in the file (its frame is {B})")
    site: str = Field("R", description="the site on the fixed body that is {R} (the F/T sensor frame)")
    start: tuple[float, float, float] = Field((-0.25, 0.10, 0.0), description="held part's start [x, y, yaw] in {R}")
    grasp_width: float = Field(0.03, gt=0, description="finger width on the held part (across the pads), m")
    height: float = Field(0.05, gt=0, description="held part's height, m")
    grasp_height: float = Field(0.038, gt=0, description="grasp centre above {B}, m")
    hole_depth: float = Field(0.025, gt=0, description="hole floor to rim, m")
    hole_half_width: float = Field(0.0155, gt=0, description="hole half-width (or radius), m")
    clearance: float = Field(0.0005, ge=0, description="gap per side (radial) between the parts, m")
    chamfer: float = Field(0.0, ge=0, description="lead-in on the rim, m")
    wall_thickness: float = Field(0.01, gt=0, description="the fixed part's wall around the hole, m")
    below: float = Field(0.005, ge=0, description="the fixed part's extent below {R}, m")
    friction_parts: float = Field(0.3, gt=0, description="table friction (the parts keep their own)")
    round_part: bool = Field(False, description="the held part is round (any yaw is the same; no twist)")

    _inertia: dict = PrivateAttr(default_factory=dict)

    @property
    def path(self) -> Path:
        if self.scene.startswith(BUILTIN):
            return ASSETS / self.scene[len(BUILTIN) :]
        return Path(self.scene).expanduser()

    @model_validator(mode="after")
    def _readable(self):
        import mujoco

        spec = self._spec()  # one line naming what is missing
        for b in (self.fixed_body, self.held_body):
            for g in spec.body(b).geoms:
                if g.type == mujoco.mjtGeom.mjGEOM_MESH:
                    raise ValueError(
                        f"scene {self.scene!r}: body {b!r} has a mesh geom ({g.name or 'unnamed'}); "
                        "build the parts from primitives (a mesh collides as its convex hull)"
                    )
        m = spec.compile()
        for b in (self.fixed_body, self.held_body):  # mass, centre of mass and inertia in the body's frame
            i = m.body(b).id
            self._inertia[b] = (
                float(m.body_mass[i]),
                *(tuple(map(float, a[i])) for a in (m.body_ipos, m.body_iquat, m.body_inertia)),
            )
        return self

    def _spec(self):
        import mujoco

        path = self.path
        if not path.is_file():
            raise ValueError(f"scene {self.scene!r}: no such MJCF file")
        try:
            spec = mujoco.MjSpec.from_file(str(path))
        except Exception as e:  # MuJoCo's parser says where
            raise ValueError(f"scene {self.scene!r}: not a readable MJCF ({str(e).splitlines()[0]})") from None
        bodies = [b.name for b in spec.bodies]
        for what, name in (("fixed_body", self.fixed_body), ("held_body", self.held_body)):
            if name not in bodies:
                raise ValueError(
                    f"scene {self.scene!r} has no body {name!r} ({what}); bodies: "
                    f"{', '.join(b for b in bodies if b and b != 'world')}"
                )
        if self.site not in [s.name for s in spec.body(self.fixed_body).sites]:
            raise ValueError(
                f"scene {self.scene!r}: body {self.fixed_body!r} has no site {self.site!r} (the F/T frame {{R}})"
            )
        return spec

    # the generic vocabulary ------------------------------------------------------------------------
    part_start = property(lambda s: s.start)
    part_width = property(lambda s: s.grasp_width)
    part_height = property(lambda s: s.height)
    part_mass = property(lambda s: s._inertia[s.held_body][0])
    depth = property(lambda s: s.hole_depth)
    friction = property(lambda s: s.friction_parts)
    below_R = property(lambda s: s.below)
    hole_half = property(lambda s: s.hole_half_width)
    outer_half = property(lambda s: s.hole_half_width + s.wall_thickness)
    yaw_period = property(lambda s: float(2 * np.pi) if s.round_part else float(np.pi / 2))
    twist_ok = property(lambda s: not s.round_part)
    held_name = property(lambda s: s.held_body)
    fixed_name = property(lambda s: s.fixed_body)

    # the parts --------------------------------------------------------------------------------------
    def _copy(self, src_body, dst_body, T_dst_src: np.ndarray, names, rgba) -> None:
        """The source body's geoms (in its frame) and its inertia onto ``dst_body``, ``T_dst_src`` between them."""
        for k, g in enumerate(src_body.geoms):
            T = T_dst_src @ _pose(g.pos, g.quat)
            new = dst_body.add_geom(
                name=names(k),
                type=g.type,
                size=list(g.size),
                pos=list(map(float, T[:3, 3])),
                quat=[float(v) for v in matrix_to_quat(T[:3, :3], order="wxyz")],
            )
            _solid(new, float(g.friction[0]), rgba)
        mass, ipos, iquat, inertia = self._inertia[src_body.name]
        T_i = T_dst_src @ _pose(ipos, iquat)
        dst_body.explicitinertial = True
        dst_body.mass = mass
        dst_body.ipos = list(map(float, T_i[:3, 3]))
        dst_body.iquat = [float(v) for v in matrix_to_quat(T_i[:3, :3], order="wxyz")]
        dst_body.inertia = list(map(float, inertia))

    def add_fixed_part(self, body) -> None:
        fixed = self._spec().body(self.fixed_body)
        site = next(s for s in fixed.sites if s.name == self.site)
        self._copy(
            fixed,
            body,
            np.linalg.inv(_pose(site.pos, site.quat)),
            lambda k: f"rec_{self.fixed_body}_{k}",
            _RGBA["receptacle"],
        )

    def add_held_part(self, body) -> None:
        self._copy(
            self._spec().body(self.held_body),
            body,
            np.eye(4),
            lambda k: "box_geom" if k == 0 else f"held_{self.held_body}_{k}",
            _RGBA["box"],
        )


register_task("file", FileTask)
