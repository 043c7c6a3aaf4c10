"""What a robot is (kind ``robot``: ``RobotConfig``) and its batched float64 kinematics ``RobotModel``.

Frames: {S} robot base (``robot.base_link``), {F} flange (``robot.tool_link``), {E} tool frame =
{F} * T_F_E (``robot.tool_xyz``/``tool_rpy``; default 0.120 m along z_F, the grasp point of the
task's parallel gripper). {E} coincides with the project's {G} gripper convention: z = approach,
x = finger opening.

The built-in robots (``robot=gen3`` by default, ``panda``, ``ur5e``) and a URDF the user brings
(``robot=urdf``) are in :mod:`lfd.kinematics.robots`; each registers its config model (its numbers
as the defaults) with ``RobotModel`` as the implementation, so ``registry.build("robot", cfg)`` and
``RobotModel(cfg)`` are the same.

``fk``/``jacobian`` go through pytorch-kinematics (a float64 SerialChain whose fixed transforms
are re-set from a float64 parse of the URDF: the library parses numbers in float32), with the
joint limits read by us (the library reports [0, 0] for continuous joints). The solver's hot path
uses the hand-fused kernel in :mod:`lfd.kinematics.chain_kernel`, built from the same float64 numbers
(a joint axis other than +z is folded into the fixed transforms around it).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from functools import cached_property
from pathlib import Path
from typing import ClassVar

import numpy as np
from pydantic import Field, field_validator

from lfd.errors import ConfigError, InputError
from lfd.kinematics import urdf as U
from lfd.kinematics.joint_gains import joint_inertia, nominal_gains
from lfd.registry import Params

MIN_DOF = 6


def _spread(v):
    """One number means the same value on every joint (``robot.frictionloss=0.1``)."""
    return [v] if isinstance(v, (int, float)) and not isinstance(v, bool) else v


class RobotConfig(Params):
    """Section ``robot``: the URDF and its links, the tool frame, limits, replay dynamics, nominal gains,
    the controller rate, the calibration's base markers and the export's names. Per-joint lists have one
    value per movable joint from the base to the tool link (a single number: the same on every joint)."""

    ASSET: ClassVar[Path | None] = None  # a built-in's packaged URDF (written by its module)
    # a built-in's URDF writer, (tool_xyz, tool_rpy, continuous_limit) -> text: its tool frame regenerated
    URDF_TEXT: ClassVar[Callable[..., str] | None] = None

    urdf: str = Field("", description="URDF path; '' = the built-in robot's packaged URDF")
    base_link: str = Field("", description="base link {S}; '' = the URDF tree's root above tool_link")
    tool_link: str = Field("", description="flange link {F} the task's gripper is mounted on")
    tool_xyz: tuple[float, float, float] = Field((0.0, 0.0, 0.120), description="{E} origin in {F}, m")
    tool_rpy: tuple[float, float, float] = Field((0.0, 0.0, 0.0), description="{E} orientation in {F}, rad")
    continuous_limit: float = Field(
        2 * math.pi, gt=0, le=100.0, description="|q| limit given to continuous joints, rad; 2 pi = a cable-managed arm"
    )
    velocity_scale: float = Field(1.0, gt=0, le=1.0, description="fraction of the velocity limits used")
    q_lower: list[float] | None = Field(None, description="joint lower limits, rad; null = the URDF's")
    q_upper: list[float] | None = Field(None, description="joint upper limits, rad; null = the URDF's")
    qd_max: list[float] | None = Field(None, description="joint velocity limits, rad/s; null = the URDF's")
    tau_max: list[float] | None = Field(None, description="joint torque limits, N m; null = the URDF's effort")
    qdd_max: list[float] | None = Field(
        None, description="joint acceleration limits the export checks, rad/s^2; null = none published (unchecked)"
    )
    home: list[float] | None = Field(
        None,
        description="home posture, rad (the solver's start before converging to the task); "
        "null = the middle of each joint's range",
    )
    base_z: float | None = Field(
        None, description="base height in {R}, m; null = on the table (task.table_height - task.p_W_R z)"
    )
    armature: float = Field(0.1, ge=0, description="replay: joint armature, kg m^2")
    damping: float = Field(0.5, ge=0, description="replay: joint viscous damping, N m s/rad")
    frictionloss: list[float] = Field([0.1], description="replay: joint Coulomb friction, N m")
    stiffness: list[float] | None = Field(
        None,
        description="nominal joint impedance K, N m/rad (the controllers' default); null = M_ii omega^2, M_ii "
        "the joint's inertia at home, omega 30 rad/s (lfd.kinematics.joint_gains)",
    )
    impedance_damping: list[float] | None = Field(
        None, description="nominal joint impedance D, N m s/rad; null = 2 zeta sqrt(K M_ii), zeta 0.4, at most 30"
    )
    null_damping: list[float] | None = Field(
        None,
        description="nominal null-space damping of the Cartesian controllers, N m s/rad; null = impedance_damping / 10",
    )
    control_rate_hz: float = Field(1000.0, gt=0, le=10000, description="the controller's rate on the real arm, Hz")
    base_markers: dict[str, tuple[float, float, float]] = Field(
        {
            "S1": (0.070, 0.000, 0.040),
            "S2": (0.000, 0.070, 0.090),
            "S3": (-0.070, 0.000, 0.060),
            "S4": (0.000, -0.070, 0.120),
            "S5": (0.050, 0.050, 0.140),
        },
        description="calibration: markers on the base link in {S}, m (>= 3, not collinear)",
    )
    calibrate_joints: list[bool] | None = Field(
        None, description="calibration: which joint offsets are identified (null = all)"
    )
    export_joint_names: list[str] | None = Field(
        None, description="export: the real controller's joint names (null = the URDF's)"
    )
    export_controller: str = Field("joint_trajectory_controller", description="export: the real arm's controller")

    _fl = field_validator("frictionloss", "stiffness", "impedance_damping", "null_damping", mode="before")(
        classmethod(lambda cls, v: _spread(v))
    )

    @field_validator("urdf")
    @classmethod
    def _urdf_exists(cls, v: str) -> str:
        if v and not Path(v).expanduser().is_file():
            raise ValueError(f"URDF file {v!r} does not exist; expected a path to a .urdf file or ''")
        return v

    def urdf_path(self) -> Path:
        if self.urdf:
            return Path(self.urdf).expanduser()
        if self.ASSET is None:
            raise ConfigError("config error: robot.urdf='': expected a path to the arm's URDF file")
        return self.ASSET

    def urdf_text_with_tool(self, text: str) -> str:
        """URDF text whose ``tool_frame`` is this config's {E} (a built-in regenerates its own; a user's
        URDF is returned unchanged)."""
        if self.urdf or self.URDF_TEXT is None:
            return text
        return self.URDF_TEXT(self.tool_xyz, self.tool_rpy, self.continuous_limit)


def _per_joint(cfg: RobotConfig, key: str, n: int, default):
    v = getattr(cfg, key)
    if v is None:
        return np.asarray(default, float)
    v = np.asarray(v if len(v) != 1 else v * n, float)
    if v.shape != (n,):
        raise ConfigError(
            f"config error: robot.{key}={list(getattr(cfg, key))}: {len(v)} values; expected {n} "
            f"(one per joint of the arm) or one"
        )
    return v


def _z_to(axis) -> np.ndarray:
    """A rotation taking +z to the unit ``axis`` (folds a joint axis into the fixed transforms)."""
    a = np.asarray(axis, float)
    a = a / np.linalg.norm(a)
    c = float(a[2])
    if c > 1 - 1e-15:
        return np.eye(3)
    if c < -1 + 1e-15:
        return np.diag([1.0, -1.0, -1.0])
    v = np.cross([0.0, 0.0, 1.0], a)
    K = np.array([[0, -v[2], v[1]], [v[2], 0, -v[0]], [-v[1], v[0], 0]])
    return np.eye(3) + K + K @ K / (1 + c)


def _as_tensor(q, dtype=None):
    import torch

    dtype = dtype or torch.float64
    t = q if isinstance(q, torch.Tensor) else torch.as_tensor(np.asarray(q), dtype=dtype)
    return t.to(dtype)


class RobotModel:
    """Batched kinematics of a serial arm with n >= 6 revolute/continuous joints, float64 torch.

    Attributes (numpy, float64): ``q_lower``, ``q_upper`` (n,) rad, ``qd_max`` (n,) rad/s (after
    ``velocity_scale``), ``tau_max`` (n,) N m, ``home`` (n,), ``stiffness``/``impedance_damping``
    (n,), ``frictionloss`` (n,), ``T_F_E`` (4, 4), ``joint_origins`` (n, 4, 4) = fixed transform before
    each joint (its axis turned onto z), ``T_last_F`` (4, 4) last joint frame -> flange.
    """

    def __init__(self, cfg: RobotConfig | None = None):
        if cfg is None:
            cfg = robot_config({})
        self.cfg = cfg
        path = cfg.urdf_path()
        self.urdf_path = path
        src = str(path)
        try:
            self.urdf_text = path.read_text(encoding="utf-8")
        except UnicodeDecodeError as e:  # a binary file (a .c3d, a mesh) named as the URDF
            raise InputError(
                f"{path}: not a URDF (byte {e.start} is not UTF-8 text); expected the arm's robot description, "
                "an XML .urdf file"
            ) from None
        except OSError as e:
            raise InputError(f"{path}: unreadable URDF ({e})") from None
        if not cfg.tool_link:
            raise ConfigError(
                f"config error: robot.tool_link='': expected the flange link of {path} the gripper "
                "is mounted on (robot.tool_link=LINK)"
            )
        tool = cfg.tool_link
        root, chain = U.parse_serial_chain(self.urdf_text, tool, source=src, base_link=cfg.base_link or None)
        self.root_link, self.chain_joints = root, chain
        movable = [j for j in chain if j.type != "fixed"]
        for j in movable:
            if j.type not in ("revolute", "continuous"):
                raise InputError(
                    f"{src}: joint {j.name} is {j.type}; expected revolute or continuous joints "
                    f"between {root} and {tool}"
                )
            if (
                j.type == "revolute"
                and (j.lower is None or j.upper is None)
                and (cfg.q_lower is None or cfg.q_upper is None)
            ):
                raise InputError(
                    f"{src}: joint {j.name} (revolute) has no <limit lower= upper=>; expected "
                    "position limits (or robot.q_lower/q_upper)"
                )
            if (j.velocity is None and cfg.qd_max is None) or (j.effort is None and cfg.tau_max is None):
                raise InputError(
                    f"{src}: joint {j.name} has no velocity/effort limit; expected <limit velocity= "
                    "effort=> (or robot.qd_max/tau_max)"
                )
            if not np.any(np.asarray(j.axis, float)):
                raise InputError(f"{src}: joint {j.name} axis {j.axis}; expected a nonzero axis")
        self.n = len(movable)
        if self.n < MIN_DOF:
            raise InputError(f"{src}: {self.n} movable joints from {root} to {tool}; expected at least {MIN_DOF}")
        masses = U.link_masses(self.urdf_text, src)
        for j in chain:
            m = masses.get(j.child)
            if j.type != "fixed" and (m is None or m <= 0):
                raise InputError(
                    f"{src}: link {j.child} (below joint {j.name}) has no inertial mass; the replay "
                    "needs <inertial> with a positive <mass> on every moving link"
                )
        self.joint_names = [j.name for j in movable]
        self.joint_specs = movable
        # fixed transform before each movable joint (fixed joints in between are folded in; an axis
        # other than +z is turned onto z by R and R^T goes into the next transform)
        origins, T_acc = [], np.eye(4)
        for j in chain:
            T_acc = T_acc @ U.origin_matrix(j.xyz, j.rpy)
            if j.type != "fixed":
                R = np.eye(4)
                R[:3, :3] = _z_to(j.axis)
                origins.append(T_acc @ R)
                T_acc = R.T
        self.joint_origins = np.stack(origins)
        self.T_last_F = T_acc
        self.T_F_E = U.origin_matrix(cfg.tool_xyz, cfg.tool_rpy)
        n, cl = self.n, cfg.continuous_limit
        self.continuous = np.array([j.type == "continuous" for j in movable])
        self.q_lower = _per_joint(cfg, "q_lower", n, [j.lower if j.type == "revolute" else -cl for j in movable])
        self.q_upper = _per_joint(cfg, "q_upper", n, [j.upper if j.type == "revolute" else cl for j in movable])
        if np.any(self.q_lower >= self.q_upper):
            raise ConfigError(
                f"config error: robot.q_lower/q_upper: lower >= upper on joint "
                f"{self.joint_names[int(np.argmax(self.q_lower >= self.q_upper))]}"
            )
        self.qd_max = _per_joint(cfg, "qd_max", n, [j.velocity for j in movable]) * cfg.velocity_scale
        self.tau_max = _per_joint(cfg, "tau_max", n, [j.effort for j in movable])
        self.qdd_max = None if cfg.qdd_max is None else _per_joint(cfg, "qdd_max", n, None)
        self.frictionloss = _per_joint(cfg, "frictionloss", n, None)
        self.home = _per_joint(cfg, "home", n, np.where(self.continuous, 0.0, (self.q_lower + self.q_upper) / 2))
        if np.any(self.home < self.q_lower) or np.any(self.home > self.q_upper):
            raise ConfigError(
                f"config error: robot.home={self.home.tolist()}: outside the joint limits "
                f"[{self.q_lower.round(3).tolist()}, {self.q_upper.round(3).tolist()}]"
            )
        if cfg.stiffness is None or cfg.impedance_damping is None:
            inertia = joint_inertia(chain, U.link_inertials(self.urdf_text, src), self.home, cfg.armature)
            K = nominal_gains(inertia)[0]
        self.stiffness = _per_joint(cfg, "stiffness", n, K if cfg.stiffness is None else None)
        # a stiffness of the config's own with a null damping: 2 zeta sqrt(K M) = the rule's D on M sqrt(K / K_rule)
        zeta_D = None if cfg.impedance_damping is not None else nominal_gains(inertia * np.sqrt(self.stiffness / K))[1]
        self.impedance_damping = _per_joint(cfg, "impedance_damping", n, zeta_D)
        self.null_damping = _per_joint(cfg, "null_damping", n, self.impedance_damping / 10.0)
        self.calibrate_joints = _per_joint(cfg, "calibrate_joints", n, np.ones(n)).astype(bool)
        self.export_joint_names = list(cfg.export_joint_names or self.joint_names)
        if len(self.export_joint_names) != n:
            raise ConfigError(
                f"config error: robot.export_joint_names: {len(self.export_joint_names)} names; "
                f"expected {n} ({', '.join(self.joint_names)})"
            )

    def urdf_with_tool(self) -> str:
        """URDF text whose ``tool_frame`` is this config's {E} (a built-in's regenerated with robot.tool_xyz/
        tool_rpy/continuous_limit; a user URDF is returned unchanged)."""
        return self.cfg.urdf_text_with_tool(self.urdf_text)

    # ------------------------------------------------------------------ pytorch-kinematics path
    @cached_property
    def chain(self):
        """pytorch-kinematics float64 SerialChain to the flange, fixed transforms in exact float64."""
        import pytorch_kinematics as pk
        import torch

        ch = pk.build_serial_chain_from_urdf(
            self.urdf_text, self.chain_joints[-1].child, root_link_name=self.root_link
        ).to(dtype=torch.float64)
        by_child = {j.child: j for j in self.chain_joints}
        offs = ch._static_offsets.clone()
        for idx, name in ch.idx_to_frame.items():
            if name in by_child:
                offs[idx] = torch.as_tensor(U.origin_matrix(by_child[name].xyz, by_child[name].rpy))
        ch._static_offsets = offs
        axes = np.array([j.axis for j in self.joint_specs], float)
        ch.axes = torch.as_tensor(axes / np.linalg.norm(axes, axis=1, keepdims=True), dtype=torch.float64)
        ch._serial_dof_axes = ch.axes.clone()
        if ch.get_joint_parameter_names() != self.joint_names:
            raise RuntimeError(f"joint order mismatch {ch.get_joint_parameter_names()} vs {self.joint_names}")
        return ch

    def _check_q(self, q):
        import torch

        q = _as_tensor(q)
        if q.ndim == 1:
            q = q.unsqueeze(0)
        if q.shape[-1] != self.n:
            raise ValueError(f"q has shape {tuple(q.shape)}; expected (B, {self.n})")
        return q.to(torch.float64)

    def fk(self, q):
        """Tool pose T_S_E, (B, 4, 4) float64 torch, for q (B, n) (numpy or torch)."""
        import torch

        q = self._check_q(q)
        T_S_F = self.chain.forward_kinematics_tensor(q)[self.chain._serial_eef_frame_idx]
        return T_S_F @ torch.as_tensor(self.T_F_E)

    def jacobian(self, q):
        """Geometric Jacobian of {E} in {S}, (B, 6, n): rows [v; w], linear first."""
        import torch

        q = self._check_q(q)
        J = self.chain.jacobian(q, locations=torch.as_tensor(self.T_F_E[:3, 3]))
        return J

    def fk_jacobian(self, q):
        """(T_S_E (B,4,4), J (B,6,n)) in one pass."""
        import torch

        q = self._check_q(q)
        J, T_S_F = self.chain.jacobian(q, locations=torch.as_tensor(self.T_F_E[:3, 3]), ret_eef_pose=True)
        # pk returns T_S_F @ Transform3d(pos) (no tool rotation); recompose with the full tool
        T_S_F = T_S_F.clone()
        T_S_F[:, :3, 3] -= torch.einsum("bij,j->bi", T_S_F[:, :3, :3], torch.as_tensor(self.T_F_E[:3, 3]))
        return T_S_F @ torch.as_tensor(self.T_F_E), J

    # ------------------------------------------------------------------ fused (fast) path
    @cached_property
    def kernel(self):
        """The hand-fused float64 kernel (FK, J, Hessian) built from the same numbers."""
        from lfd.kinematics.chain_kernel import FusedKinematics

        return FusedKinematics(self.joint_origins, self.T_last_F @ self.T_F_E)

    def clip(self, q):
        return np.clip(q, self.q_lower, self.q_upper)


def robot_config(raw: dict | RobotConfig | None = None, where: str = "robot") -> RobotConfig:
    """A validated robot section from a raw dict (no ``name``: the default robot, as in runs made before
    the kind existed), a validated one, or None (the defaults)."""
    from lfd import registry

    if isinstance(raw, RobotConfig):
        return raw
    import lfd.kinematics.robots  # noqa: F401  (the built-in robots register; not every built-in: lfd-export stays light)

    raw = dict(raw or {})
    raw.setdefault("name", DEFAULT_ROBOT)
    return registry.validate_section("robot", raw, path=where)


def load_robot(cfg: RobotConfig | dict | None = None) -> RobotModel:
    """A ``RobotModel`` from a validated section, a raw dict or the defaults."""
    return RobotModel(robot_config(cfg))


DEFAULT_ROBOT = "gen3"
