"""Where the simulated robot really put the tool and the box, at the grasp and at the release.

Calibration is judged here, beside the success test. The true tool of the simulated robot
(``lfd.sim.true_arm.TrueArm`` of the trial's logged link angles) against the tool the plan asked
for in {R} (the placement's base and q_hat through the nominal model): at the grasp (the first
reference sample the gripper closes; the tool is still in free space, so this is the robot's
positioning error) and, sideways only, at the release (the last closed sample; the box is in the
receptacle by then, so the contact holds the tool and its height says little). Also at the
release: the box in the true tool frame (the in-hand offset) and, at the end, the box's position
in the receptacle (the seat error).
"""

from __future__ import annotations

import numpy as np

from lfd.geometry import quat_to_matrix
from lfd.kinematics.robot import RobotModel
from lfd.sim.gripper_command import grasp_levels, grasp_state


def grasp_times(plan) -> tuple[float, float] | None:
    """Reference times of the first and the last closed sample of the grasp (None if it never closes)."""
    task = plan.task
    d = np.clip(np.asarray(plan.d, float), 0.0, task.gripper.open_width)
    closed = np.flatnonzero(grasp_state(d, *grasp_levels(task.part_width, task.gripper.open_width, plan.replay)))
    return None if closed.size == 0 else (float(plan.t[closed[0]]), float(plan.t[closed[-1]]))


def planned_tool(placement, t: float, robot_cfg=None) -> np.ndarray:
    """(4, 4) the tool pose in {R} the plan asks for at reference time t (placement base, nominal model)."""
    q = np.array([np.interp(t, placement.t, np.asarray(placement.q)[:, j]) for j in range(np.shape(placement.q)[1])])
    return np.asarray(placement.T_R_S, float) @ RobotModel(robot_cfg).fk(q[None]).detach().numpy()[0]


ERRORS = ("tool_grasp_mm", "tool_release_xy_mm", "in_hand_mm", "seat_mm")


def release_errors(plan, placement, results, arm) -> dict:
    """Per-trial errors at the grasp and the release, and the plan's own seat bias; plain python, mm.

    ``tool_grasp_mm``: |true tool - planned tool| at the grasp; ``tool_release_xy_mm``: the same in
    (x, y) of {R} at the release; ``in_hand_mm``: the box origin's lateral (x, y) offset in the true
    tool frame at the release; ``seat_mm``: |final box (x, y)| in {R}. ``plan_xy_mm``: the planned
    tool's (x, y) in {R} at the release, the bias the reference itself brings to the seat (the
    undisplaced box is grasped centred under the planned grasp)."""
    times = grasp_times(plan)
    if times is None:
        return {}
    T_grasp, T_rel = (planned_tool(placement, t, plan.robot) for t in times)
    per = []
    for r in results:
        jg, jr = (int(np.argmin(np.abs(r.t - t))) for t in times)
        Tg, Tr = arm.tool_in_R(np.stack([r.q[jg], r.q[jr]]))
        T_box = np.eye(4)
        T_box[:3, :3] = quat_to_matrix(r.box_pose[jr, 3:], "wxyz")
        T_box[:3, 3] = r.box_pose[jr, :3]
        in_hand = np.linalg.inv(Tr) @ T_box
        per.append(
            {
                "tool_grasp_mm": float(np.linalg.norm(Tg[:3, 3] - T_grasp[:3, 3]) * 1e3),
                "tool_grasp_dxyz_mm": ((Tg[:3, 3] - T_grasp[:3, 3]) * 1e3).tolist(),
                "tool_release_xy_mm": float(np.linalg.norm(Tr[:2, 3] - T_rel[:2, 3]) * 1e3),
                "in_hand_mm": float(np.hypot(*in_hand[:2, 3]) * 1e3),
                "seat_mm": float(np.hypot(*r.checks["xy_mm"])),
            }
        )
    return {
        "grasp_t_s": times[0],
        "release_t_s": times[1],
        "plan_xy_mm": (T_rel[:2, 3] * 1e3).tolist(),
        "trials": per,
        **{f"{k}_mean": float(np.mean([p[k] for p in per])) for k in ERRORS},
    }
