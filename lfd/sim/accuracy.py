"""Where the simulated robot really put the tool and the box, at the moment the grasp opens.

Calibration is judged here, beside the success test: at the release (the last reference sample
the gripper is closed) the true tool of the simulated robot (``lfd.sim.true_arm.TrueArm`` of the
trial's logged link angles) against the tool the plan asked for in {R} (the placement's base and
q_hat through the nominal model), the box in the true tool frame (the in-hand offset) and the
box's final position in the receptacle (the seat error).
"""
from __future__ import annotations

import numpy as np

from lfd.geometry import quat_to_matrix
from lfd.kinematics.robot import Gen3Model
from lfd.sim.trial import grasp_state


def release_time(plan) -> float | None:
    """Reference time of the last closed sample of the grasp (None if the reference never closes)."""
    r, task = plan.replay, plan.task
    d = np.clip(np.asarray(plan.d, float), 0.0, None)
    closed = np.flatnonzero(grasp_state(d, task.box_size + r.grasp_width_tol, task.box_size + r.release_width_tol))
    return None if closed.size == 0 else float(plan.t[closed[-1]])


def planned_tool(placement, t: float, robot_cfg=None) -> np.ndarray:
    """(4, 4) the tool pose in {R} the plan asks for at reference time t (placement base, nominal model)."""
    q = np.array([np.interp(t, placement.t, np.asarray(placement.q)[:, j]) for j in range(7)])
    return np.asarray(placement.T_R_S, float) @ Gen3Model(robot_cfg).fk(q[None]).detach().numpy()[0]


def release_errors(plan, placement, results, arm) -> dict:
    """Per-trial errors at the release and the plan's own seat bias; plain python, mm.

    ``tool_mm``: |true tool - planned tool| (position); ``in_hand_mm``: the box origin's lateral
    (x, y) offset in the true tool frame; ``seat_mm``: |final box (x, y)| in {R}. ``plan_xy_mm``: the
    planned tool's (x, y) in {R} at the release, the bias the reference itself brings to the seat
    (the undisplaced box is grasped centred under the planned grasp)."""
    t_rel = release_time(plan)
    if t_rel is None:
        return {}
    T_plan = planned_tool(placement, t_rel, plan.robot)
    per = []
    for r in results:
        j = int(np.argmin(np.abs(r.t - t_rel)))
        T_true = arm.tool_in_R(r.q[j][None])[0]
        T_box = np.eye(4)
        T_box[:3, :3] = quat_to_matrix(r.box_pose[j, 3:], "wxyz")
        T_box[:3, 3] = r.box_pose[j, :3]
        in_hand = np.linalg.inv(T_true) @ T_box
        per.append({"tool_mm": float(np.linalg.norm(T_true[:3, 3] - T_plan[:3, 3]) * 1e3),
                    "tool_dxyz_mm": ((T_true[:3, 3] - T_plan[:3, 3]) * 1e3).tolist(),
                    "in_hand_mm": float(np.hypot(*in_hand[:2, 3]) * 1e3),
                    "seat_mm": float(np.hypot(*r.checks["xy_mm"]))})
    return {"release_t_s": t_rel, "plan_xy_mm": (T_plan[:2, 3] * 1e3).tolist(), "trials": per,
            **{f"{k}_mean": float(np.mean([p[k] for p in per])) for k in ("tool_mm", "in_hand_mm", "seat_mm")}}
