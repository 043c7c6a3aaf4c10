"""Calibration implementations (registry kind ``calibration``).

They estimate the simulated robot's joint offsets dq_true and base T_R_S_true, which
``lfd.world.robot_error`` draws from the ``robot_error`` section. A method is called with
``(model, q_task, T_R_S_nominal, robot, rng)``: ``robot`` is the simulated robot it measures
(``lfd.sim.true_arm.TrueArm``: ``robot.truth`` holds its drawn errors, ``robot.tool_in_R(q)`` the
true tool poses, ``robot.encoders(q, rng)`` what its encoders read at rest).

``joint_offsets``: the base pose is re-estimated from markers on the base (point registration),
then dq and a base correction are fitted by Levenberg-Marquardt to mocap measurements of markers
on the tool at ``n_poses`` joint configurations around the task (batched Jacobians, no loop over
poses). The measurements come from the simulated robot, not from the model the fit uses: its
link-length errors, its elastic joints under gravity, its encoder noise and the mocap's marker
noise are in them, so the fit is least squares against a model that cannot match exactly.
``none``: nominal values (dq = 0, the placement's base).
"""

from __future__ import annotations

import numpy as np
from pydantic import Field

from lfd.calibration.core import fit_joint_offsets, register_points
from lfd.errors import ConfigError
from lfd.registry import Params, register
from lfd.types import Calibration
from lfd.world.markers import DEFAULT_GRIPPER

# markers on the robot's gripper, in {E}: the hand-held gripper's default layout ({E} = {G})
DEFAULT_TOOL_MARKERS = DEFAULT_GRIPPER


def numpy_kinematics(model):
    """(fk, jac) numpy callables from a ``lfd.kinematics.robot.RobotModel``."""

    def fk(q):
        return model.fk(np.atleast_2d(q)).detach().numpy()

    def jac(q):
        return model.jacobian(np.atleast_2d(q)).detach().numpy()

    return fk, jac


class NoneParams(Params):
    pass


@register("calibration", "none", params=NoneParams)
class NoCalibration:
    """Nominal values: no joint offsets, the placement's base pose."""

    def __init__(self, params: NoneParams):
        self.params = params

    def __call__(self, model, q_task, T_R_S_nominal, robot, rng) -> tuple[Calibration, dict]:
        t = robot.truth
        return Calibration(
            dq=np.zeros(model.n),
            T_R_S=np.asarray(T_R_S_nominal, float).copy(),
            dq_true=t.dq,
            T_R_S_true=t.T_R_S,
            method="none",
        ), {}


class JointOffsetsParams(Params):
    n_poses: int = Field(20, ge=3, le=10000, description="joint configurations measured (tens in practice)")
    pose_spread_deg: float = Field(25.0, ge=0, description="uniform spread of each joint around the task path, deg")
    marker_noise_mm: float = Field(0.2, ge=0, description="mocap noise per marker coordinate (1 sigma), mm")
    tool_markers: dict[str, tuple[float, float, float]] = Field(
        default_factory=lambda: dict(DEFAULT_TOOL_MARKERS), description="markers in {E}, m"
    )
    base_markers: dict[str, tuple[float, float, float]] | None = Field(
        None, description="markers in {S}, m; null = the robot's (robot.base_markers)"
    )
    refine_base: bool = Field(True, description="refine the base jointly with dq (base + tool markers)")
    iterations: int = Field(30, ge=1, le=1000)


@register("calibration", "joint_offsets", params=JointOffsetsParams)
class JointOffsets:
    def __init__(self, params: JointOffsetsParams):
        self.params = params
        if len(params.tool_markers) < 3 or (params.base_markers is not None and len(params.base_markers) < 3):
            raise ConfigError("config error: calibration.tool_markers/base_markers: expected >= 3 markers each")

    def measure(self, model, q_task, robot, rng):
        """Simulated mocap session on the simulated robot: its encoder readings (offsets, elastic
        deflection under gravity, noise), its tool markers and its base markers in {R} (true poses
        + marker noise)."""
        p = self.params
        T_true = robot.truth.T_R_S
        idx = np.linspace(0, len(q_task) - 1, p.n_poses).round().astype(int)
        spread = np.deg2rad(p.pose_spread_deg)
        q_true = np.clip(q_task[idx] + rng.uniform(-spread, spread, (p.n_poses, model.n)), model.q_lower, model.q_upper)
        q_m = robot.encoders(q_true, rng)
        P_E = np.array(list(p.tool_markers.values()), float)
        P_S = np.array(list((p.base_markers if p.base_markers is not None else model.cfg.base_markers).values()), float)
        s = p.marker_noise_mm * 1e-3
        T_R_E = robot.tool_in_R(q_true)
        X_tool = np.einsum("nij,mj->nmi", T_R_E[:, :3, :3], P_E) + T_R_E[:, None, :3, 3]
        X_tool = X_tool + rng.normal(0, s, X_tool.shape)
        X_base = P_S @ T_true[:3, :3].T + T_true[:3, 3] + rng.normal(0, s, P_S.shape)
        return q_m, X_tool, P_E, X_base, P_S

    def __call__(self, model, q_task, T_R_S_nominal, robot, rng) -> tuple[Calibration, dict]:
        dq_true, T_true = robot.truth.dq, robot.truth.T_R_S
        q_m, X_tool, P_E, X_base, P_S = self.measure(model, np.asarray(q_task, float), robot, rng)
        T_base = register_points(P_S, X_base)  # base from its own markers
        fk, jac = numpy_kinematics(model)
        fit = fit_joint_offsets(
            fk,
            jac,
            q_m,
            X_tool,
            P_E,
            T_base,
            P_S,
            X_base,
            refine_base=self.params.refine_base,
            iters=self.params.iterations,
            joints=model.calibrate_joints,
        )
        cal = Calibration(dq=fit.dq, T_R_S=fit.T_R_S, dq_true=dq_true, T_R_S_true=T_true, method="joint_offsets")
        return cal, {
            "residual_rms_mm_before": fit.rms_before_m * 1e3,
            "residual_rms_mm_after": fit.rms_after_m * 1e3,
            "iterations": fit.iterations,
            "dq_std_deg": np.rad2deg(fit.dq_std).tolist(),
            "n_poses": self.params.n_poses,
        }
