"""URDF text in and out, every number in float64 (pytorch-kinematics parses numbers in float32).

``write_urdf(arm, ...)`` writes the URDF of an arm described by an :class:`ArmSpec` (the built-in
robots of :mod:`lfd.kinematics.robots`: their numbers live in their own modules) with:

- exact angles (17 digits);
- continuous joints written as ``continuous`` **with** a ``<limit>`` element giving lower/upper =
  -/+ ``continuous_limit``. URDF readers ignore lower/upper on continuous joints
  (pytorch-kinematics even reports [0, 0]), so :mod:`lfd.kinematics.robot` reads the limits itself;
- collision and visual geometry as simple cylinders (one per link, spanning a segment of the link
  frame, usually from its joint to the next) instead of meshes;
- a fixed ``tool_joint`` adding the ``tool_frame`` link {E} at ``tool_xyz``/``tool_rpy`` in the
  flange link. {E} follows the project's {G} gripper convention: z = approach (out of the flange),
  x = finger opening.

``parse_serial_chain(text, tip, base)`` reads the joints from a base link to a tip link, with one-line
errors naming the link or joint where the URDF is not a serial chain between them.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from dataclasses import dataclass, field

import numpy as np

from lfd.errors import InputError

PI = math.pi
HALF_PI = math.pi / 2


@dataclass(frozen=True)
class ArmSpec:
    """An arm's published numbers. ``joints``: (name, type, parent, child, xyz, rpy, (lower, upper) or
    None, effort N m, velocity rad/s), every axis the local z; ``fixed``: (name, parent, child, xyz, rpy)
    after the last joint (to the flange); ``inertials``: link -> (mass kg, CoM xyz m, (ixx, ixy, ixz,
    iyy, iyz, izz) kg m^2 about the CoM), optionally a 4th item, the inertial frame's rpy (rad);
    ``geometry``: link -> (radius m, segment start xyz, segment end xyz) in the link frame."""

    name: str
    base_link: str
    flange_link: str
    joints: list
    fixed: list
    inertials: dict
    geometry: dict
    header: tuple[str, ...] = ()  # comment lines after the first (which names the generator)
    material: tuple[str, str] = ("grey", "0.75 0.75 0.78 1")
    extra: dict = field(default_factory=dict)


def _f(x: float) -> str:
    return repr(float(x))


def _v(xs) -> str:
    return " ".join(_f(x) for x in xs)


def _cylinder_origin(a, b) -> tuple[tuple, tuple, float]:
    """Origin (xyz, rpy) and length of a cylinder (axis = its local z) spanning segment a -> b."""
    a, b = np.asarray(a, float), np.asarray(b, float)
    d = b - a
    length = float(np.linalg.norm(d))
    u = d / length
    # rotation taking z to u: roll about x then pitch about y (rpy = (r, p, 0))
    # R z = (cos r sin p, -sin r, cos r cos p)
    roll = math.atan2(-u[1], math.hypot(u[0], u[2]))
    pitch = math.atan2(u[0], u[2])
    mid = (a + b) / 2
    # rounded to 1e-10 (m, rad): libm's atan2/hypot differ in the last bits between CPUs, and the
    # generated asset must be the same text on every machine
    r10 = lambda x: round(float(x), 10)  # noqa: E731
    return tuple(r10(x) for x in mid), (r10(roll), r10(pitch), 0.0), r10(length)


def write_urdf(arm: ArmSpec, tool_xyz, tool_rpy, continuous_limit: float, first_line: str) -> str:
    """The URDF text of ``arm`` with the tool frame {E} and the continuous joints' limits."""
    out = [
        '<?xml version="1.0"?>',
        f"<!-- {first_line}",
        *arm.header,
        f"     limits +/-{continuous_limit:.6f} rad (cable-managed option; readers may ignore them).",
        f"     tool_frame {{E}}: xyz {_v(tool_xyz)} rpy {_v(tool_rpy)} in {arm.flange_link}",
        "     (z = approach, x = finger opening). Do not edit: regenerate. -->",
        f'<robot name="{arm.name}">',
    ]
    mat, rgba = arm.material

    def link(name):
        out.append(f'  <link name="{name}">')
        if name in arm.inertials:
            m, c, (ixx, ixy, ixz, iyy, iyz, izz), *rot = arm.inertials[name]
            out.append("    <inertial>")
            out.append(f'      <origin xyz="{_v(c)}" rpy="{_v(rot[0]) if rot else "0 0 0"}"/>')
            out.append(f'      <mass value="{_f(m)}"/>')
            out.append(
                f'      <inertia ixx="{_f(ixx)}" ixy="{_f(ixy)}" ixz="{_f(ixz)}" iyy="{_f(iyy)}" '
                f'iyz="{_f(iyz)}" izz="{_f(izz)}"/>'
            )
            out.append("    </inertial>")
        if name in arm.geometry:
            r, a, b = arm.geometry[name]
            xyz, rpy, length = _cylinder_origin(a, b)
            for tag in ("visual", "collision"):
                out.append(f"    <{tag}>")
                out.append(f'      <origin xyz="{_v(xyz)}" rpy="{_v(rpy)}"/>')
                out.append(f'      <geometry><cylinder radius="{_f(r)}" length="{_f(length)}"/></geometry>')
                if tag == "visual":
                    out.append(f'      <material name="{mat}"><color rgba="{rgba}"/></material>')
                out.append(f"    </{tag}>")
        out.append("  </link>")

    def fixed(name, parent, child, xyz, rpy):
        link(child)
        out.append(f'  <joint name="{name}" type="fixed">')
        out.append(f'    <origin xyz="{_v(xyz)}" rpy="{_v(rpy)}"/>')
        out.append(f'    <parent link="{parent}"/>')
        out.append(f'    <child link="{child}"/>')
        out.append("  </joint>")

    link(arm.base_link)
    for name, jtype, parent, child, xyz, rpy, lim, effort, vel in arm.joints:
        link(child)
        lo, hi = lim if lim is not None else (-continuous_limit, continuous_limit)
        out.append(f'  <joint name="{name}" type="{jtype}">')
        out.append(f'    <origin xyz="{_v(xyz)}" rpy="{_v(rpy)}"/>')
        out.append(f'    <parent link="{parent}"/>')
        out.append(f'    <child link="{child}"/>')
        out.append('    <axis xyz="0 0 1"/>')
        out.append(f'    <limit lower="{_f(lo)}" upper="{_f(hi)}" effort="{_f(effort)}" velocity="{_f(vel)}"/>')
        out.append("  </joint>")
    for f in arm.fixed:
        fixed(*f)
    fixed("tool_joint", arm.flange_link, "tool_frame", tool_xyz, tool_rpy)
    out.append("</robot>")
    return "\n".join(out) + "\n"


# ----------------------------------------------------------------------------------------------
# float64 reader of a serial chain


@dataclass(frozen=True)
class JointSpec:
    name: str
    type: str  # revolute | continuous | fixed | prismatic
    parent: str
    child: str
    xyz: tuple[float, float, float]
    rpy: tuple[float, float, float]
    axis: tuple[float, float, float]
    lower: float | None
    upper: float | None
    effort: float | None
    velocity: float | None


def rpy_to_matrix(rpy) -> np.ndarray:
    """URDF fixed-axis roll-pitch-yaw: R = Rz(yaw) Ry(pitch) Rx(roll)."""
    r, p, y = (float(v) for v in rpy)
    cr, sr, cp, sp, cy, sy = math.cos(r), math.sin(r), math.cos(p), math.sin(p), math.cos(y), math.sin(y)
    return np.array(
        [
            [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
            [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
            [-sp, cp * sr, cp * cr],
        ]
    )


def origin_matrix(xyz, rpy) -> np.ndarray:
    T = np.eye(4)
    T[:3, :3] = rpy_to_matrix(rpy)
    T[:3, 3] = np.asarray(xyz, float)
    return T


def _floats(s: str | None, n: int, default, where: str) -> tuple:
    if s is None:
        return tuple(default)
    parts = s.split()
    try:
        if len(parts) != n:
            raise ValueError
        return tuple(float(p) for p in parts)
    except ValueError:
        raise InputError(f"{where}: expected {n} numbers, got {s!r}") from None


def _root(urdf_text: str, source: str):
    try:
        return ET.fromstring(urdf_text)
    except ET.ParseError as e:
        raise InputError(f"{source}: not valid XML ({e}); expected a URDF file") from None


def parse_serial_chain(
    urdf_text: str, tip_link: str, source: str = "<urdf>", base_link: str | None = None
) -> tuple[str, list[JointSpec]]:
    """(base link, joints from it to ``tip_link`` in order), every number in float64; ``base_link``
    None = the tree's root above ``tip_link``."""
    root = _root(urdf_text, source)
    by_child: dict[str, JointSpec] = {}
    for j in root.findall("joint"):
        name = j.get("name", "?")
        where = f"{source}: joint {name}"
        o = j.find("origin")
        xyz = _floats(o.get("xyz") if o is not None else None, 3, (0, 0, 0), where + " origin xyz")
        rpy = _floats(o.get("rpy") if o is not None else None, 3, (0, 0, 0), where + " origin rpy")
        a = j.find("axis")
        axis = _floats(a.get("xyz") if a is not None else None, 3, (1, 0, 0), where + " axis")
        lim = j.find("limit")

        def g(k, lim=lim, where=where):
            v = lim.get(k) if lim is not None else None
            return None if v is None else _floats(v, 1, (), f"{where} limit {k}")[0]

        parent, child = j.find("parent"), j.find("child")
        if parent is None or child is None:
            raise InputError(f"{where}: missing <parent> or <child>; expected both link names")
        spec = JointSpec(
            name,
            j.get("type", "fixed"),
            parent.get("link"),
            child.get("link"),
            xyz,
            rpy,
            axis,
            g("lower"),
            g("upper"),
            g("effort"),
            g("velocity"),
        )
        if spec.child in by_child:
            raise InputError(
                f"{source}: link {spec.child!r} is the child of two joints ({by_child[spec.child].name}, "
                f"{name}); expected a tree (a serial chain from the base to the tool link)"
            )
        by_child[spec.child] = spec
    links = {ln.get("name") for ln in root.findall("link")}
    for what, ln in (("tool", tip_link), ("base", base_link)):
        if ln is not None and ln not in links:
            raise InputError(f"{source}: {what} link {ln!r} not found; expected one of {sorted(links)}")
    chain = []
    cur = tip_link
    while cur in by_child and cur != base_link:
        chain.append(by_child[cur])
        cur = by_child[cur].parent
    if base_link is not None and cur != base_link:
        raise InputError(
            f"{source}: link {tip_link!r} does not hang below base link {base_link!r} (its chain "
            f"reaches the root {cur!r}); expected a serial chain of joints from the base to the tool link"
        )
    chain.reverse()
    return cur, chain


def link_masses(urdf_text: str, source: str = "<urdf>") -> dict[str, float | None]:
    """Every link's inertial mass, kg (None where it has no ``<inertial>``)."""
    out = {}
    for ln in _root(urdf_text, source).findall("link"):
        m = ln.find("inertial/mass")
        out[ln.get("name")] = (
            None if m is None else _floats(m.get("value"), 1, (0,), f"{source}: link {ln.get('name')} mass")[0]
        )
    return out


def link_inertials(urdf_text: str, source: str = "<urdf>") -> dict[str, tuple[float, np.ndarray, np.ndarray]]:
    """Every link with an ``<inertial>``: (mass kg, T_L_C (4, 4) its CoM frame in the link frame, the
    inertia tensor about the CoM in that frame (3, 3) kg m^2)."""
    out = {}
    for ln in _root(urdf_text, source).findall("link"):
        el = ln.find("inertial")
        if el is None:
            continue
        where = f"{source}: link {ln.get('name')} inertial"
        o, m, i = el.find("origin"), el.find("mass"), el.find("inertia")
        xyz = _floats(o.get("xyz") if o is not None else None, 3, (0, 0, 0), where + " origin xyz")
        rpy = _floats(o.get("rpy") if o is not None else None, 3, (0, 0, 0), where + " origin rpy")
        mass = _floats(m.get("value") if m is not None else None, 1, (0,), where + " mass")[0]
        keys = ("ixx", "ixy", "ixz", "iyy", "iyz", "izz")
        xx, xy, xz, yy, yz, zz = (
            _floats(i.get(k) if i is not None else None, 1, (0,), f"{where} {k}")[0] for k in keys
        )
        out[ln.get("name")] = (mass, origin_matrix(xyz, rpy), np.array([[xx, xy, xz], [xy, yy, yz], [xz, yz, zz]]))
    return out
