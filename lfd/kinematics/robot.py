"""The robot model: section ``robot`` (RobotConfig) and the batched float64 kinematics ``Gen3Model``.

Frames: {S} robot base (``base_link``), {F} flange (``end_effector_link``), {E} tool frame =
{F} * T_F_E (``robot.tool_xyz``/``tool_rpy``; default 0.120 m along z_F like a Robotiq 2F-85).
{E} coincides with the project's {G} gripper convention: z = approach, x = finger opening.

``fk``/``jacobian`` go through pytorch-kinematics (a float64 SerialChain whose fixed transforms
are re-set from a float64 parse of the URDF: the library parses numbers in float32), with the
joint limits read by us (the library reports [0, 0] for continuous joints). The solver's hot path
uses the hand-fused kernel in :mod:`lfd.kinematics.chain_kernel`, built from the same float64 numbers.
"""
from __future__ import annotations

import math
from functools import cached_property
from pathlib import Path

import numpy as np
from pydantic import Field, field_validator

from lfd.config import format_validation_error
from lfd.errors import ConfigError, InputError
from lfd.kinematics import urdf as U
from lfd.registry import Params, register_section

# Kinova's "Home" posture (0, 15, 180, 230, 0, 55, 90) deg (joint 4 as the signed -130 deg) with the
# wrist (joint 6) at -35 deg instead of 55 so that the tool points straight down (z_E = -z_S) at
# about (0.29, 0, 0.15) m in {S}: the tasks here grasp from above.
KINOVA_HOME = tuple(round(math.radians(a), 6) for a in (0.0, 15.0, 180.0, -130.0, 0.0, -35.0, 90.0))


class RobotConfig(Params):
    """Section ``robot``: which URDF, the tool frame, limits the solver uses, base height."""

    urdf: str = Field("", description="URDF path; '' = the packaged lfd/kinematics/assets/gen3.urdf")
    end_effector_link: str = Field("end_effector_link", description="flange link {F} the tool hangs on")
    tool_xyz: tuple[float, float, float] = Field((0.0, 0.0, 0.120), description="{E} origin in {F}, m")
    tool_rpy: tuple[float, float, float] = Field((0.0, 0.0, 0.0), description="{E} orientation in {F}, rad")
    continuous_limit: float = Field(
        2 * math.pi, gt=0, le=100.0,
        description="|q| limit given to continuous joints (1, 3, 5, 7), rad; 2 pi = cable-managed option")
    velocity_scale: float = Field(1.0, gt=0, le=1.0, description="fraction of the URDF velocity limits used")
    home: tuple[float, float, float, float, float, float, float] = Field(
        KINOVA_HOME, description="home posture, rad (the solver's start before converging to the task)")
    base_z: float | None = Field(
        None, description="base height in {R}, m; null = on the table (task.table_height - task.p_W_R z)")
    armature: float = Field(0.1, ge=0, description="replay: joint armature, kg m^2 (Kinova publishes none)")
    damping: float = Field(0.5, ge=0, description="replay: joint damping, N m s/rad")
    frictionloss: tuple[float, float] = Field(
        (0.2, 0.1), description="replay: joint Coulomb friction of the large (J1-4) and small (J5-7) actuators, "
                                "N m (assumed: the friction left under the Gen3's joint-torque loop)")

    @field_validator("urdf")
    @classmethod
    def _urdf_exists(cls, v: str) -> str:
        if v and not Path(v).expanduser().is_file():
            raise ValueError(f"URDF file {v!r} does not exist; expected a path to a .urdf file or ''")
        return v


register_section("robot", RobotConfig)


def _as_tensor(q, dtype=None):
    import torch

    dtype = dtype or torch.float64
    t = q if isinstance(q, torch.Tensor) else torch.as_tensor(np.asarray(q), dtype=dtype)
    return t.to(dtype)


class Gen3Model:
    """Batched kinematics of a serial arm (the Gen3 by default), float64 torch.

    Attributes (numpy, float64): ``q_lower``, ``q_upper`` (7,) rad, ``qd_max`` (7,) rad/s (after
    ``velocity_scale``), ``tau_max`` (7,) N m, ``home`` (7,), ``T_F_E`` (4, 4), ``joint_origins``
    (7, 4, 4) = fixed transform before each joint, ``T_last_F`` (4, 4) last joint frame -> flange.
    """

    def __init__(self, cfg: RobotConfig | None = None):
        self.cfg = cfg = cfg or RobotConfig()
        path = Path(cfg.urdf).expanduser() if cfg.urdf else U.ASSET
        self.urdf_path = path
        self.urdf_text = path.read_text()
        root, chain = U.parse_serial_chain(self.urdf_text, cfg.end_effector_link, source=str(path))
        self.root_link = root
        movable = [j for j in chain if j.type != "fixed"]
        if any(j.type not in ("revolute", "continuous") for j in movable):
            raise InputError(f"{path}: only revolute/continuous joints are supported; got "
                             f"{[j.type for j in movable]}")
        self.n = len(movable)
        if self.n != 7:
            raise InputError(f"{path}: {self.n} movable joints from {root} to {cfg.end_effector_link}; expected 7")
        self.joint_names = [j.name for j in movable]
        self.joint_specs = movable
        # fixed transform before each movable joint (fixed joints in between are folded in)
        origins, T_acc = [], np.eye(4)
        for j in chain:
            T_acc = T_acc @ U.origin_matrix(j.xyz, j.rpy)
            if j.type != "fixed":
                if not np.allclose(j.axis, (0, 0, 1), atol=1e-12):
                    raise InputError(f"{path}: joint {j.name} axis {j.axis}; expected '0 0 1' (local z)")
                origins.append(T_acc)
                T_acc = np.eye(4)
        self.joint_origins = np.stack(origins)
        self.T_last_F = T_acc
        self.T_F_E = U.origin_matrix(cfg.tool_xyz, cfg.tool_rpy)
        self.q_lower = np.array([j.lower if j.type == "revolute" and j.lower is not None else -cfg.continuous_limit
                                 for j in movable])
        self.q_upper = np.array([j.upper if j.type == "revolute" and j.upper is not None else cfg.continuous_limit
                                 for j in movable])
        self.continuous = np.array([j.type == "continuous" for j in movable])
        for j in movable:
            if j.velocity is None or j.effort is None:
                raise InputError(f"{path}: joint {j.name} has no velocity/effort limit; expected <limit velocity= effort=>")
        self.qd_max = np.array([j.velocity for j in movable]) * cfg.velocity_scale
        self.tau_max = np.array([j.effort for j in movable])
        self.home = np.asarray(cfg.home, float)
        if np.any(self.home < self.q_lower) or np.any(self.home > self.q_upper):
            raise ConfigError(f"config error: robot.home={list(cfg.home)}: outside the joint limits "
                             f"[{self.q_lower.round(3).tolist()}, {self.q_upper.round(3).tolist()}]")

    def urdf_with_tool(self) -> str:
        """URDF text whose ``tool_frame`` is this config's {E} (packaged Gen3: regenerated with
        robot.tool_xyz/tool_rpy/continuous_limit; a user URDF is returned unchanged)."""
        if self.cfg.urdf:
            return self.urdf_text
        return U.gen3_urdf(self.cfg.tool_xyz, self.cfg.tool_rpy, self.cfg.continuous_limit)

    # ------------------------------------------------------------------ pytorch-kinematics path
    @cached_property
    def chain(self):
        """pytorch-kinematics float64 SerialChain to the flange, fixed transforms in exact float64."""
        import pytorch_kinematics as pk
        import torch

        ch = pk.build_serial_chain_from_urdf(self.urdf_text, self.cfg.end_effector_link,
                                             root_link_name=self.root_link).to(dtype=torch.float64)
        _, chain = U.parse_serial_chain(self.urdf_text, self.cfg.end_effector_link)
        by_child = {j.child: j for j in chain}
        offs = ch._static_offsets.clone()
        for idx, name in ch.idx_to_frame.items():
            if name in by_child:
                offs[idx] = torch.as_tensor(U.origin_matrix(by_child[name].xyz, by_child[name].rpy))
        ch._static_offsets = offs
        ch.axes = torch.as_tensor(np.array([j.axis for j in self.joint_specs]), dtype=torch.float64)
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
        """Tool pose T_S_E, (B, 4, 4) float64 torch, for q (B, 7) (numpy or torch)."""
        import torch

        q = self._check_q(q)
        T_S_F = self.chain.forward_kinematics_tensor(q)[self.chain._serial_eef_frame_idx]
        return T_S_F @ torch.as_tensor(self.T_F_E)

    def jacobian(self, q):
        """Geometric Jacobian of {E} in {S}, (B, 6, 7): rows [v; w], linear first."""
        import torch

        q = self._check_q(q)
        J = self.chain.jacobian(q, locations=torch.as_tensor(self.T_F_E[:3, 3]))
        return J

    def fk_jacobian(self, q):
        """(T_S_E (B,4,4), J (B,6,7)) in one pass."""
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


def load_robot(cfg: RobotConfig | dict | None = None) -> Gen3Model:
    """A ``Gen3Model`` from a validated section, a raw dict or the defaults."""
    if isinstance(cfg, dict):
        from pydantic import ValidationError

        try:
            cfg = RobotConfig.model_validate(cfg)
        except ValidationError as e:
            raise ConfigError(format_validation_error(e, prefix="robot")) from None
    return Gen3Model(cfg)
