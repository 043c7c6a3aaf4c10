"""Stage ``calibration``: joint offsets and base pose of the simulated robot (see methods.py).

The method measures the simulated robot (``lfd.sim.true_arm.TrueArm``: its link-length errors, elastic
joints and encoder noise included; the task's gripper on its flange), so the stage reads ``task`` too.
"""

from __future__ import annotations

import numpy as np

from lfd import registry
from lfd.geometry import se3_inv, so3_angle
from lfd.kinematics.robot import RobotModel
from lfd.placement import require_feasible
from lfd.sim.true_arm import TrueArm, draw_sim_robot
from lfd.stage import StageResult, StageSpec
from lfd.types import Calibration


def calibration_errors(cal: Calibration, T_R_S_nominal: np.ndarray) -> dict:
    """Estimated vs true offsets and base, plain python (the summary's ``calibration`` section)."""
    out: dict = {"method": cal.method, "dq_est_deg": np.rad2deg(cal.dq).tolist()}
    if cal.dq_true is not None:
        err = np.rad2deg(cal.dq - cal.dq_true)
        out["dq_true_deg"] = np.rad2deg(cal.dq_true).tolist()
        out["dq_error_deg"] = err.tolist()
        out["dq_error_max_deg"] = float(np.abs(err).max())
        out["dq_error_rms_deg"] = float(np.sqrt(np.mean(err**2)))
    if cal.T_R_S_true is not None:
        for name, T in (("base_error", cal.T_R_S), ("base_error_nominal", T_R_S_nominal)):
            D = se3_inv(cal.T_R_S_true) @ T
            out[f"{name}_mm"] = float(np.linalg.norm(D[:3, 3]) * 1e3)
            out[f"{name}_deg"] = float(np.rad2deg(so3_angle(D[:3, :3])))
    return out


def run_calibration(ctx, inputs) -> StageResult:
    placement = require_feasible(inputs["placement"]["placement"], "calibration", ctx.result_dir("placement"))
    model = RobotModel(ctx.cfg.robot)
    truth = draw_sim_robot(ctx.cfg.robot_error, placement.T_R_S, ctx.cfg.robot)
    method = registry.build("calibration", ctx.cfg.calibration)
    cal, info = method(
        model, placement.q, placement.T_R_S, TrueArm(truth, ctx.cfg.robot, ctx.cfg.task), ctx.rng("calibration")
    )
    summary = {**calibration_errors(cal, placement.T_R_S), **info}
    return StageResult(artefacts={"calibration": cal}, summary=summary)


SPEC = StageSpec("calibration", ("calibration", "robot", "robot_error", "task"), ("placement",), run_calibration)
