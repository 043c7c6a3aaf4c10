"""What the real robot needs to replay a run: the plan read from the run's artefacts (never recomputed).

Joint targets are on the robot's *measured* joints, as the replay commands them: the placement's
q_hat(t) at the chosen base minus the calibration's joint offsets (``Calibration.dq`` is
q_true - q_measured, so the encoders read q_hat - dq when the true joints stand at q_hat). The
velocities are the placement's qd(t) (offsets are constant). ``lfd.export.motion`` wraps the plan
in a lead-in from the arm's current posture (``q_start``, at rest) and a lead-out to rest, so the
first and the last point stand still, and checks velocity and acceleration against the robot's
limits; ``time_scale`` > 1 slows the plan down uniformly. ``resample`` puts the motion on a fixed
control rate (e.g. the 1 kHz of Kortex low-level servoing) by linear interpolation.

Gripper: the reference finger distance d(t) in metres, the Robotiq 2F-85 position 1 - d / 0.085
clipped to [0, 1] (0 = open at 85 mm, 1 = closed: the Kortex API's convention), and the position
ros2_kortex's ``robotiq_gripper_controller`` takes in its ``control_msgs/action/GripperCommand``
goals: the knuckle joint angle, 0.81 rad at closed (its hardware interface divides by 0.81).
Gains: the run's joint impedance stiffness and damping per joint (the replay's controller section);
a run replayed with another controller, or not replayed, gets the robot's nominal gains, said in
``RobotPlan.notes``. Joint names and the controller: the robot config's ``export_joint_names`` (its
URDF's joints by default) and ``export_controller``.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np
from pydantic import ValidationError

from lfd.artefacts import ArtefactStore
from lfd.control.controllers import JointImpedanceParams, with_robot_gains
from lfd.errors import InputError, LfdError
from lfd.export.motion import at_rest_motion, check_limits
from lfd.kinematics.robot import load_robot
from lfd.placement import require_feasible

ROBOTIQ_2F85_STROKE_M = 0.085  # finger distance when fully open
# ros2_kortex hardware_interface.cpp: knuckle angle = Robotiq position (0..1) * 0.81 rad
ROBOTIQ_2F85_KNUCKLE_CLOSED_RAD = 0.81


@dataclass
class RobotPlan:
    t: np.ndarray  # (T,) s, time from start of the trajectory (lead-in included), t[0] = 0
    q: np.ndarray  # (T, n) rad, measured-joint targets q_hat - dq
    qd: np.ndarray  # (T, n) rad/s, zero at the first and the last point
    qdd: np.ndarray  # (T, n) rad/s^2
    finger_distance: np.ndarray  # (T,) m
    gripper_position: np.ndarray  # (T,) Robotiq 2F-85 position, 0 open .. 1 closed
    stiffness: np.ndarray  # (n,) N*m/rad
    damping: np.ndarray  # (n,) N*m*s/rad
    joint_offsets: np.ndarray  # (n,) rad, the dq subtracted from q_hat
    joint_names: list[str]
    T_R_S: np.ndarray  # (4, 4) the chosen base pose in the receptacle frame {R}
    T_R_S_calibrated: np.ndarray | None  # (4, 4) the calibration's re-estimate of it, if any
    segment: np.ndarray  # (T,) int: 0 lead-in, 1 the run's plan, 2 lead-out
    controller: str = "joint_trajectory_controller"  # the real arm's controller (robot.export_controller)
    source: dict = field(default_factory=dict)  # run dir, stage hashes
    notes: list[str] = field(default_factory=list)


def gripper_position(d: np.ndarray) -> np.ndarray:
    """Finger distance (m) -> Robotiq 2F-85 position command 0 (open) .. 1 (closed)."""
    return np.clip(1.0 - np.asarray(d, float) / ROBOTIQ_2F85_STROKE_M, 0.0, 1.0)


def knuckle_position(gripper: np.ndarray) -> np.ndarray:
    """Robotiq 2F-85 position 0..1 -> the knuckle angle (rad) ros2_kortex's gripper controller takes."""
    return ROBOTIQ_2F85_KNUCKLE_CLOSED_RAD * np.asarray(gripper, float)


def resample(plan: RobotPlan, rate_hz: float) -> RobotPlan:
    """The plan on the clock t0 + k / rate_hz (k = 0 .. up to the last sample), linearly interpolated."""
    n = int(np.floor((plan.t[-1] - plan.t[0]) * rate_hz + 1e-9)) + 1
    t = plan.t[0] + np.arange(n) / rate_hz

    def lerp(x):
        return np.stack([np.interp(t, plan.t, x[:, j]) for j in range(x.shape[1])], 1)

    d = np.interp(t, plan.t, plan.finger_distance)
    seg = plan.segment[np.clip(np.searchsorted(plan.t, t, side="right") - 1, 0, len(plan.t) - 1)]
    return replace(
        plan,
        t=t,
        q=lerp(plan.q),
        qd=lerp(plan.qd),
        qdd=lerp(plan.qdd),
        finger_distance=d,
        gripper_position=gripper_position(d),
        segment=seg,
    )


def _check_limits(where: Path, t: np.ndarray, q: np.ndarray, qd: np.ndarray, robot) -> None:
    """A plan for a real robot (``robot``: its ``RobotModel``): finite, increasing times, joints within the
    position limits (a crafted or damaged placement artefact is refused, not exported; velocities and
    accelerations are checked on the exported motion, after its time scale, by ``check_limits``)."""
    n = robot.n
    if t.ndim != 1 or len(t) < 2 or not np.isfinite(t).all() or np.any(np.diff(t) <= 0):
        raise InputError(
            f"{where}/placement: t is not finite and increasing ({len(t)} points over "
            f"{float(np.ptp(t)) if t.size else 0:.3f} s); refusing to export it"
        )
    if q.shape != (len(t), n) or qd.shape != (len(t), n) or not (np.isfinite(q).all() and np.isfinite(qd).all()):
        raise InputError(
            f"{where}/placement: q {q.shape}, qd {qd.shape} are not finite (T, {n}) arrays; refusing to export"
        )
    slack = 1e-3  # rad: the solver's own tolerance at a limit
    bad = np.flatnonzero(np.any((q < robot.q_lower - slack) | (q > robot.q_upper + slack), axis=0))
    if bad.size:
        j = int(bad[0])
        raise InputError(
            f"{where}/placement: joint {robot.joint_names[j]} q from {q[:, j].min():.3f} to "
            f"{q[:, j].max():.3f} rad, outside its limits [{robot.q_lower[j]:.3f}, {robot.q_upper[j]:.3f}] "
            "rad; refusing to export it"
        )


def load_plan(
    run_dir: str | Path, lead_in_s: float = 5.0, q_start=None, lead_out_s: float = 2.0, time_scale: float = 1.0
) -> RobotPlan:
    """The run's plan for a real arm standing at ``q_start`` (7 measured joints, rad; default: the plan's
    first posture, said in the notes), at rest at both ends, checked against the robot's limits."""
    if not lead_in_s > 0:
        raise InputError(
            f"--lead-in-s {lead_in_s}: expected a time > 0 s (the arm must start at rest and "
            "move to the plan's first point, which already moves)"
        )
    run_dir = Path(run_dir)
    if not run_dir.is_dir():
        raise InputError(f"{run_dir}: not a folder; expected a run directory (run_dir=... of an lfd run)")
    store = ArtefactStore(run_dir)
    if store.manifest("placement") is None:
        raise InputError(
            f"{run_dir}: no finished placement stage; lfd-export needs a run with a placement "
            "(run lfd with stages including placement)"
        )
    placement = require_feasible(store.load("placement")["placement"], "lfd-export", store.stage_dir("placement"))
    try:
        robot = load_robot((store.manifest("placement") or {}).get("config", {}).get("robot") or {})
    except LfdError as e:
        raise InputError(f"{run_dir}: the placement's robot: {e}") from None
    notes: list[str] = []
    source = {"run_dir": str(run_dir.resolve()), "placement": store.current_hash("placement")}
    cal = None
    if store.manifest("calibration") is not None:
        cal = store.load("calibration")["calibration"]
        source["calibration"] = store.current_hash("calibration")
        dq = np.asarray(cal.dq, float)
    else:
        dq = np.zeros(robot.n)
        notes.append("no calibration stage: joint offsets 0")
    if cal is not None:
        D = np.linalg.solve(np.asarray(placement.T_R_S, float), np.asarray(cal.T_R_S, float))
        mm, deg = np.linalg.norm(D[:3, 3]) * 1e3, np.rad2deg(np.arccos(np.clip((np.trace(D[:3, :3]) - 1) / 2, -1, 1)))
        if mm > 1.0 or deg > 0.1:
            notes.append(
                f"the calibration puts the base {mm:.1f} mm / {deg:.2f} deg from the chosen one; this plan is "
                "for the chosen base (the simulated replay retargets to the estimate): stand the robot there"
            )
    gains = _gains(store, notes, robot)
    names = robot.export_joint_names
    q_plan = np.asarray(placement.q, float) - dq
    _check_limits(
        store.stage_dir("placement"), np.asarray(placement.t, float), q_plan, np.asarray(placement.qd, float), robot
    )
    if q_start is None:
        q_start = q_plan[0]
        notes.append(
            "no --start-q: the lead-in starts at rest at the plan's first posture; give the arm's current "
            "joints (measured, rad) with --start-q"
        )
    q_start = np.asarray(q_start, float)
    if q_start.shape != (robot.n,) or not np.all(np.isfinite(q_start)):
        raise InputError(f"--start-q {q_start.tolist()}: expected {robot.n} finite joint angles in rad")
    # a continuous joint read as, e.g., 6.0 rad stands where 6.0 - 2 pi does: the lead-in takes the short way
    q_start = np.where(robot.continuous, q_plan[0] + (q_start - q_plan[0] + np.pi) % (2 * np.pi) - np.pi, q_start)
    t_plan = (np.asarray(placement.t, float) - placement.t[0]) * time_scale
    t, q, qd, qdd, seg = at_rest_motion(
        t_plan, q_plan, np.asarray(placement.qd, float) / time_scale, q_start, lead_in_s, lead_out_s
    )
    check_limits(t, qd, qdd, seg, robot.qd_max, robot.qdd_max, names, lead_in_s, lead_out_s, time_scale)
    d_plan = np.asarray(placement.d, float)
    d = np.concatenate([np.full((seg == 0).sum(), d_plan[0]), d_plan, np.full((seg == 2).sum(), d_plan[-1])])
    return RobotPlan(
        t=t,
        q=q,
        qd=qd,
        qdd=qdd,
        finger_distance=d,
        gripper_position=gripper_position(d),
        stiffness=np.asarray(gains.stiffness, float),
        damping=np.asarray(gains.damping, float),
        joint_offsets=dq,
        joint_names=names,
        controller=robot.cfg.export_controller,
        T_R_S=np.asarray(placement.T_R_S, float),
        T_R_S_calibrated=None if cal is None else np.asarray(cal.T_R_S, float),
        segment=seg,
        source=source,
        notes=notes,
    )


def _gains(store: ArtefactStore, notes: list[str], robot) -> JointImpedanceParams:
    ctrl = ((store.manifest("replay") or {}).get("config") or {}).get("controller")
    nominal = {"stiffness": None, "damping": None}
    if not ctrl:
        notes.append("no replay stage: the robot's nominal joint impedance gains")
        ctrl = nominal
    elif ctrl.get("name") != "joint_impedance":
        notes.append(f"replayed with controller {ctrl.get('name')!r}: the robot's nominal joint impedance gains")
        ctrl = nominal
    try:
        return JointImpedanceParams(
            **with_robot_gains({"stiffness": ctrl.get("stiffness"), "damping": ctrl.get("damping")}, robot)
        )
    except LfdError as e:
        raise InputError(f"{store.stage_dir('replay')}/stage.json: {e}") from None
    except ValidationError as e:
        err = e.errors()[0]
        raise InputError(f"{store.stage_dir('replay')}/stage.json: controller.{err['loc'][0]}: {err['msg']}") from None
