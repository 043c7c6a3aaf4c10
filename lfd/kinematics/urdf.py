"""The project's own Kinova Gen3 7-DoF URDF, written from Kinova's published numbers.

Source of every number: ../shared/reference/kinova_gen3.md (Kinova ``kortex_description``
``gen3_macro.xacro`` and the user guide). Differences from Kinova's file, on purpose:

- angles are exact (pi, pi/2 written to 17 digits) instead of Kinova's rounded 3.1416 / 1.5708
  (about 1.6e-5 m / 1.6e-5 rad at the flange);
- the continuous joints 1, 3, 5, 7 are written as ``continuous`` **with** a ``<limit>`` element
  giving lower/upper = -/+ ``continuous_limit`` (default 2 pi, the cable-managed ros2_kortex option).
  URDF readers ignore lower/upper on continuous joints (pytorch-kinematics even reports [0, 0]), so
  :mod:`lfd.kinematics.robot` reads the limits itself from this file;
- collision and visual geometry are simple cylinders (one per link, spanning the link from its
  joint to the next joint) instead of meshes;
- a fixed ``tool_joint`` adds the ``tool_frame`` link {E} at ``tool_xyz``/``tool_rpy`` in
  ``end_effector_link`` (default 0.120 m along z, the tool point of a Robotiq 2F-85). {E} follows the
  {G} gripper convention of the project: z = approach (out of the flange), x = finger opening.

``gen3_urdf()`` returns the text; ``assets/gen3.urdf`` is that text with the defaults
(``python -m lfd.kinematics.urdf`` rewrites it; a test checks they agree).
"""
from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from lfd.errors import InputError

PI = math.pi
HALF_PI = math.pi / 2
ASSET = Path(__file__).parent / "assets" / "gen3.urdf"
DEFAULT_TOOL_XYZ = (0.0, 0.0, 0.120)
DEFAULT_TOOL_RPY = (0.0, 0.0, 0.0)
DEFAULT_CONTINUOUS_LIMIT = 2 * PI

# name, type, parent, child, xyz, rpy, (lower, upper) or None, effort N*m, velocity rad/s
JOINTS = [
    ("joint_1", "continuous", "base_link", "shoulder_link", (0, 0, 0.15643), (PI, 0, 0), None, 39, 1.3963),
    ("joint_2", "revolute", "shoulder_link", "half_arm_1_link", (0, 0.005375, -0.12838), (HALF_PI, 0, 0), (-2.24, 2.24), 39, 1.3963),
    ("joint_3", "continuous", "half_arm_1_link", "half_arm_2_link", (0, -0.21038, -0.006375), (-HALF_PI, 0, 0), None, 39, 1.3963),
    ("joint_4", "revolute", "half_arm_2_link", "forearm_link", (0, 0.006375, -0.21038), (HALF_PI, 0, 0), (-2.57, 2.57), 39, 1.3963),
    ("joint_5", "continuous", "forearm_link", "spherical_wrist_1_link", (0, -0.20843, -0.006375), (-HALF_PI, 0, 0), None, 9, 1.2218),
    ("joint_6", "revolute", "spherical_wrist_1_link", "spherical_wrist_2_link", (0, 0.00017505, -0.10593), (HALF_PI, 0, 0), (-2.09, 2.09), 9, 1.2218),
    ("joint_7", "continuous", "spherical_wrist_2_link", "bracelet_link", (0, -0.10593, -0.00017505), (-HALF_PI, 0, 0), None, 9, 1.2218),
]
EE_JOINT = ("end_effector", "bracelet_link", "end_effector_link", (0, 0, -0.061525), (PI, 0, 0))

# link: mass kg, com xyz m, (ixx, ixy, ixz, iyy, iyz, izz) kg m^2 about the CoM
INERTIALS = {
    "base_link": (1.697, (-0.000648, -0.000166, 0.084487), (0.004622, 9e-06, 6e-05, 0.004495, 9e-06, 0.002079)),
    "shoulder_link": (1.3773, (-2.3e-05, -0.010364, -0.07336), (0.00457, 1e-06, 2e-06, 0.004831, 0.000448, 0.001409)),
    "half_arm_1_link": (1.1636, (-4.4e-05, -0.09958, -0.013278), (0.011088, 5e-06, 0, 0.001072, -0.000691, 0.011255)),
    "half_arm_2_link": (1.1636, (-4.4e-05, -0.006641, -0.117892), (0.010932, 0, -7e-06, 0.011127, 0.000606, 0.001043)),
    "forearm_link": (0.9302, (-1.8e-05, -0.075478, -0.015006), (0.008147, -1e-06, 0, 0.000631, -0.0005, 0.008316)),
    "spherical_wrist_1_link": (0.6781, (1e-06, -0.009432, -0.063883), (0.001596, 0, 0, 0.001607, 0.000256, 0.000399)),
    "spherical_wrist_2_link": (0.6781, (1e-06, -0.045483, -0.00965), (0.001641, 0, 0, 0.00041, -0.000278, 0.001641)),
    "bracelet_link": (0.364, (-9.3e-05, 0.000132, -0.022905), (0.000214, 0, 1e-06, 0.000223, -2e-06, 0.00024)),
}

# simple geometry: link -> (radius, segment start xyz, segment end xyz) in the link frame;
# a cylinder spans the segment (from the link's joint to the next joint's origin)
GEOMETRY = {
    "base_link": (0.050, (0, 0, 0.0), (0, 0, 0.15643)),
    "shoulder_link": (0.050, (0, 0, 0.0), (0, 0.005375, -0.12838)),
    "half_arm_1_link": (0.045, (0, 0, 0.0), (0, -0.21038, -0.006375)),
    "half_arm_2_link": (0.045, (0, 0, 0.0), (0, 0.006375, -0.21038)),
    "forearm_link": (0.045, (0, 0, 0.0), (0, -0.20843, -0.006375)),
    "spherical_wrist_1_link": (0.040, (0, 0, 0.0), (0, 0.00017505, -0.10593)),
    "spherical_wrist_2_link": (0.040, (0, 0, 0.0), (0, -0.10593, -0.00017505)),
    "bracelet_link": (0.040, (0, 0, 0.0), (0, 0, -0.061525)),
}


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


def gen3_urdf(
    tool_xyz=DEFAULT_TOOL_XYZ,
    tool_rpy=DEFAULT_TOOL_RPY,
    continuous_limit: float = DEFAULT_CONTINUOUS_LIMIT,
) -> str:
    """The Gen3 URDF text with the given tool frame and continuous-joint limits."""
    out = ['<?xml version="1.0"?>',
           "<!-- Kinova Gen3 7-DoF for lfd, written by lfd/kinematics/urdf.py from Kinova's published",
           "     numbers (../shared/reference/kinova_gen3.md). Exact pi. Continuous joints carry",
           f"     limits +/-{continuous_limit:.6f} rad (cable-managed option; readers may ignore them).",
           f"     tool_frame {{E}}: xyz {_v(tool_xyz)} rpy {_v(tool_rpy)} in end_effector_link",
           "     (z = approach, x = finger opening). Do not edit: regenerate. -->",
           '<robot name="gen3">']

    def link(name):
        out.append(f'  <link name="{name}">')
        if name in INERTIALS:
            m, c, (ixx, ixy, ixz, iyy, iyz, izz) = INERTIALS[name]
            out.append("    <inertial>")
            out.append(f'      <origin xyz="{_v(c)}" rpy="0 0 0"/>')
            out.append(f'      <mass value="{_f(m)}"/>')
            out.append(f'      <inertia ixx="{_f(ixx)}" ixy="{_f(ixy)}" ixz="{_f(ixz)}" iyy="{_f(iyy)}" '
                       f'iyz="{_f(iyz)}" izz="{_f(izz)}"/>')
            out.append("    </inertial>")
        if name in GEOMETRY:
            r, a, b = GEOMETRY[name]
            xyz, rpy, length = _cylinder_origin(a, b)
            for tag in ("visual", "collision"):
                out.append(f"    <{tag}>")
                out.append(f'      <origin xyz="{_v(xyz)}" rpy="{_v(rpy)}"/>')
                out.append(f'      <geometry><cylinder radius="{_f(r)}" length="{_f(length)}"/></geometry>')
                if tag == "visual":
                    out.append('      <material name="gen3_grey"><color rgba="0.75 0.75 0.78 1"/></material>')
                out.append(f"    </{tag}>")
        out.append("  </link>")

    link("base_link")
    for name, jtype, parent, child, xyz, rpy, lim, effort, vel in JOINTS:
        link(child)
        lo, hi = lim if lim is not None else (-continuous_limit, continuous_limit)
        out.append(f'  <joint name="{name}" type="{jtype}">')
        out.append(f'    <origin xyz="{_v(xyz)}" rpy="{_v(rpy)}"/>')
        out.append(f'    <parent link="{parent}"/>')
        out.append(f'    <child link="{child}"/>')
        out.append('    <axis xyz="0 0 1"/>')
        out.append(f'    <limit lower="{_f(lo)}" upper="{_f(hi)}" effort="{_f(effort)}" velocity="{_f(vel)}"/>')
        out.append("  </joint>")
    name, parent, child, xyz, rpy = EE_JOINT
    link(child)
    out.append(f'  <joint name="{name}" type="fixed">')
    out.append(f'    <origin xyz="{_v(xyz)}" rpy="{_v(rpy)}"/>')
    out.append(f'    <parent link="{parent}"/>')
    out.append(f'    <child link="{child}"/>')
    out.append("  </joint>")
    link("tool_frame")
    out.append('  <joint name="tool_joint" type="fixed">')
    out.append(f'    <origin xyz="{_v(tool_xyz)}" rpy="{_v(tool_rpy)}"/>')
    out.append('    <parent link="end_effector_link"/>')
    out.append('    <child link="tool_frame"/>')
    out.append("  </joint>")
    out.append("</robot>")
    return "\n".join(out) + "\n"


# ----------------------------------------------------------------------------------------------
# float64 reader of a serial chain (pytorch-kinematics parses numbers in float32)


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
    return np.array([
        [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
        [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
        [-sp, cp * sr, cp * cr],
    ])


def origin_matrix(xyz, rpy) -> np.ndarray:
    T = np.eye(4)
    T[:3, :3] = rpy_to_matrix(rpy)
    T[:3, 3] = np.asarray(xyz, float)
    return T


def _floats(s: str | None, n: int, default, where: str) -> tuple:
    if s is None:
        return tuple(default)
    parts = s.split()
    if len(parts) != n:
        raise ValueError(f"{where}: expected {n} numbers, got {s!r}")
    return tuple(float(p) for p in parts)


def parse_serial_chain(urdf_text: str, tip_link: str, source: str = "<urdf>") -> tuple[str, list[JointSpec]]:
    """(root link, joints from the root to ``tip_link`` in order), every number in float64."""
    try:
        root = ET.fromstring(urdf_text)
    except ET.ParseError as e:
        raise InputError(f"{source}: not valid XML ({e}); expected a URDF file") from None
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
        def g(k, lim=lim):
            return float(lim.get(k)) if lim is not None and lim.get(k) is not None else None

        parent, child = j.find("parent"), j.find("child")
        if parent is None or child is None:
            raise InputError(f"{where}: missing <parent> or <child>; expected both link names")
        spec = JointSpec(name, j.get("type", "fixed"), parent.get("link"), child.get("link"), xyz, rpy, axis,
                         g("lower"), g("upper"), g("effort"), g("velocity"))
        by_child[spec.child] = spec
    links = {ln.get("name") for ln in root.findall("link")}
    if tip_link not in links:
        raise InputError(f"{source}: link {tip_link!r} not found; expected one of {sorted(links)}")
    chain = []
    cur = tip_link
    while cur in by_child:
        chain.append(by_child[cur])
        cur = by_child[cur].parent
    chain.reverse()
    return cur, chain


if __name__ == "__main__":  # regenerate the asset
    ASSET.parent.mkdir(parents=True, exist_ok=True)
    ASSET.write_text(gen3_urdf())
    print(f"wrote {ASSET}")
