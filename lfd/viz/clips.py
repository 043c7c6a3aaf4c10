"""Clips: a compiled MuJoCo model plus the qpos of every recorded sample, rebuilt from a run directory.

    clip = replay_clip(run_dir, trial)   # the robot at the base it really stood at, q(t), the box
    clip = demo_clip(run_dir, trial)     # the task scene with the hand-held gripper along T_W_G

Both only set positions (kinematics); nothing is simulated again.

Replay (artefacts replay/replay, placement/placement, calibration/calibration; the ``task``,
``robot`` and ``replay`` sections from the replay stage's manifest): the scene of
``lfd.world.scene.build_scene`` with the arm attached by ``lfd.sim.robot.add_robot`` at the base the
replay simulated, i.e. the robot's *true* base ``Calibration.T_R_S_true`` (else
``lfd.world.robot_error.robot_truth`` of the placement's base, as ``lfd.stages.replay_plan.prepare_plan``
does). ``Replay.q`` holds the true joint angles, so arm, gripper and box agree. The Replay
artefact does not log the fingers: they follow the placement's finger distance d(t), stopped at
the box's width wherever the box lies between the pads.

Demo (demos/recordings; the ``task`` and ``markers`` sections from the demos manifest): the scene
with ``lfd.world.hand_held.add_hand``; the gripper at the ground truth ``truth["T_W_G"]``, fingers from
``truth["d_G"]``, the box at ``truth["T_W_B"]``. Recordings without ground truth (a user's
captures) use the filter's T_R_G mapped through the scene's {R} and d_G; the box is then estimated
from the grasp (rigid in the closed gripper, left where it was released).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from lfd.artefacts import ArtefactStore
from lfd.errors import LfdError
from lfd.geometry import matrix_to_quat, quat_to_matrix, rot_z
from lfd.kinematics.robot import robot_config
from lfd.sim.robot import RobotIndex, add_robot
from lfd.stages import NAMES as STAGES
from lfd.world.hand_held import add_hand, hand_ctrl
from lfd.world.markers import MarkersConfig
from lfd.world.robot_error import RobotError, robot_truth
from lfd.world.scene import T_W_R, box_rest_z_R, build_scene
from lfd.world.task import task_config


class ViewError(LfdError):
    """A run directory without what the viewer needs, or a bad trial index (exit 2)."""

    exit_code = 2


@dataclass
class Clip:
    what: str  # "replay" | "demo"
    trial: int  # index in the artefact
    label: str  # trial name
    model: Any  # mujoco.MjModel
    t: np.ndarray  # (K,) s, the artefact's clock
    qpos: np.ndarray  # (K, nq)
    camera: dict  # free camera: lookat (3,), distance, azimuth, elevation (deg)
    status: list[str] = field(default_factory=list)  # (K,) per-sample caption suffix, or []
    title: str = ""
    notes: list[str] = field(default_factory=list)  # what was reconstructed rather than recorded

    def caption(self, k: int) -> str:
        s = f"{self.title}  t = {self.t[k]:6.2f} s"
        return s + (f"  {self.status[k]}" if self.status else "")


# -- the run directory ---------------------------------------------------------------------------------


class Run:
    """Read-only access to a run directory's finished stages, with one-line errors."""

    def __init__(self, run_dir: str | Path):
        self.path = Path(run_dir)
        if not self.path.is_dir():
            raise ViewError(f"{self.path}: no such run directory")
        self.store = ArtefactStore(self.path)
        if not (self.path / "artefacts").is_dir():
            raise ViewError(
                f"{self.path}: not a run directory (no artefacts/ folder); expected the run_dir of an lfd run"
            )

    def finished(self) -> list[str]:
        return [s for s in STAGES if self.store.manifest(s) is not None]

    def need(self, stage: str, hint: str = "") -> None:
        if self.store.manifest(stage) is None:
            have = ", ".join(self.finished()) or "none"
            raise ViewError(
                f"{self.path / 'artefacts' / stage}: no finished '{stage}' stage "
                f"(finished stages here: {have}){'; ' + hint if hint else ''}"
            )

    def load(self, stage: str, name: str) -> Any:
        self.need(stage)
        try:
            arts = self.store.load(stage)
        except (OSError, ValueError, KeyError) as e:
            raise ViewError(f"{self.path / 'artefacts' / stage}: cannot read the '{stage}' artefacts ({e})") from None
        if name not in arts:
            raise ViewError(f"{self.path / 'artefacts' / stage}: no artefact '{name}' (has {sorted(arts)})")
        return arts[name]

    def section(self, stage: str, name: str, model):
        """Config section ``name`` as the stage ran it (from its manifest), else the default."""
        cfg = (self.store.manifest(stage) or {}).get("config") or {}
        raw = cfg.get(name)
        try:
            if callable(model) and not isinstance(model, type):  # a kind's validator (robot_config, task_config)
                return model(raw)
            return model() if raw is None else model.model_validate(raw)
        except Exception as e:  # pydantic ValidationError: a run of another version
            raise ViewError(
                f"{self.path / 'artefacts' / stage}: its '{name}' config does not validate ({str(e).splitlines()[0]})"
            ) from None


def check_camera(clip: Clip, camera: str | None) -> None:
    if camera is None:
        return
    import mujoco

    if mujoco.mj_name2id(clip.model, mujoco.mjtObj.mjOBJ_CAMERA, camera) < 0:
        names = [clip.model.camera(i).name for i in range(clip.model.ncam)]
        raise ViewError(
            f"--camera {camera!r}: the {clip.what} model has no such camera (has {names}; "
            f"leave it out for the fitted free camera)"
        )


def _check_trial(trial: int, n: int, what: str, where: Path) -> None:
    if n == 0:
        raise ViewError(f"--trial {trial}: {where} holds no {what} trials")
    if not 0 <= trial < n:
        plural = "s" if n != 1 else ""
        raise ViewError(f"--trial {trial}: out of range; {where} holds {n} {what} trial{plural} (0..{n - 1})")


# -- helpers ---------------------------------------------------------------------------------------------


def _pose(p, R) -> np.ndarray:
    T = np.eye(4)
    T[:3, :3] = R
    T[:3, 3] = p
    return T


def _fit_camera(points: np.ndarray, forward_xy: np.ndarray | None = None, elevation: float = -28.0) -> dict:
    """A free camera that has ``points`` (P, 3) in view, looking along ``forward_xy`` (horizontal)."""
    lo, hi = points.min(0), points.max(0)
    centre = (lo + hi) / 2
    extent = float(np.max(hi - lo))
    if forward_xy is None or np.linalg.norm(forward_xy) < 1e-9:
        forward_xy = np.array([1.0, 1.0])
    az = float(np.degrees(np.arctan2(forward_xy[1], forward_xy[0])))
    return {"lookat": centre, "distance": 1.15 * extent + 0.45, "azimuth": az, "elevation": elevation}


def _dress(spec, T_W_S: np.ndarray | None = None) -> None:
    """Viewer-only additions (visual, no collisions): a sky, and a pedestal from the floor to the robot base."""
    import mujoco

    spec.add_texture(
        name="viz_sky",
        type=mujoco.mjtTexture.mjTEXTURE_SKYBOX,
        builtin=mujoco.mjtBuiltin.mjBUILTIN_GRADIENT,
        rgb1=[0.62, 0.72, 0.86],
        rgb2=[0.18, 0.2, 0.26],
        width=256,
        height=256,
    )
    if T_W_S is not None and T_W_S[2, 3] > 0.01:
        z = float(T_W_S[2, 3])
        g = spec.worldbody.add_geom(
            name="viz_pedestal",
            type=mujoco.mjtGeom.mjGEOM_CYLINDER,
            pos=[float(T_W_S[0, 3]), float(T_W_S[1, 3]), z / 2],
            size=[0.07, z / 2, 0],
        )
        g.contype = g.conaffinity = 0
        g.group = 1
        g.rgba = [0.35, 0.36, 0.4, 1]


def _box_qpos(T_W_B: np.ndarray) -> np.ndarray:
    return np.concatenate([T_W_B[..., :3, 3], matrix_to_quat(T_W_B[..., :3, :3], order="wxyz")], -1)


def _finger_travel(m, joint: str) -> tuple[int, float]:
    j = m.joint(joint).id
    return int(m.jnt_qposadr[j]), float(m.jnt_range[j, 1])


def _contact_width(T_W_G: np.ndarray, T_W_B: np.ndarray, task) -> float | None:
    """Finger distance at which the closing pads touch the box, or None if it is not between them."""
    T_G_B = np.linalg.inv(T_W_G) @ T_W_B
    R = T_G_B[:3, :3]
    half = np.array([task.part_width / 2, task.part_width / 2, task.part_height / 2])
    c = T_G_B[:3, 3] + R @ np.array([0.0, 0.0, task.part_height / 2])  # box centre in {G}
    ext = np.abs(R) @ half  # half extents of the box along the axes of {G}
    g = task.gripper
    if abs(c[1]) > ext[1] + g.pad_width / 2 or abs(c[2]) > ext[2] + g.pad_height / 2:
        return None
    w = 2 * (abs(c[0]) + ext[0])  # coupled fingers close symmetrically about {G}
    return w if w < g.open_width else None


# -- replay ----------------------------------------------------------------------------------------------


def replay_clip(run_dir: str | Path, trial: int = 0) -> Clip:
    import mujoco

    run = Run(run_dir)
    run.need("replay", "run the pipeline through the replay stage, or view a demonstration with --what demo")
    rep = run.load("replay", "replay")
    n = int(rep.q.shape[0])
    _check_trial(trial, n, "replay", run.path / "artefacts" / "replay")
    run.need("placement", "the replay's base pose and finger distance come from it")
    placement = run.load("placement", "placement")
    task = run.section("replay", "task", task_config)
    robot_cfg = run.section("replay", "robot", robot_config)
    robot_error = run.section("replay", "robot_error", RobotError)
    notes = []
    cal = run.load("calibration", "calibration") if run.store.manifest("calibration") is not None else None
    if cal is not None and cal.T_R_S_true is not None:
        T_R_S = np.asarray(cal.T_R_S_true, float)
        notes.append("robot at its true base (calibration.T_R_S_true), where the replay simulated it")
    else:
        _, T_R_S = robot_truth(robot_error, placement.T_R_S)
        notes.append("robot at the base robot_error puts it (no calibration truth in this run)")
    T_WR = T_W_R(task)
    T_W_S = T_WR @ T_R_S
    spec = build_scene(task)
    gnames = add_robot(spec, task, T_W_S, robot_cfg)
    _dress(spec, T_W_S)
    m = spec.compile()
    d = mujoco.MjData(m)

    idx = RobotIndex.of(m, task)
    bq = int(m.jnt_qposadr[m.joint("box_free").id])
    fingers = [_finger_travel(m, j) for j in gnames.finger_joints]
    site = m.site(gnames.site).id
    t = np.asarray(rep.t, float)
    q = np.asarray(rep.q[trial], float)
    bp = np.asarray(rep.box_pose[trial], float)
    T_R_B = np.tile(np.eye(4), (len(t), 1, 1))
    T_R_B[:, :3, 3] = bp[:, :3]
    T_R_B[:, :3, :3] = quat_to_matrix(bp[:, 3:], order="wxyz")
    T_W_B = T_WR @ T_R_B
    d_ref = np.interp(t, np.asarray(placement.t, float), np.asarray(placement.d, float))
    finger_q = getattr(rep, "finger_q", None)  # (N, T, 2) if a later Replay records the fingers
    if finger_q is None:
        notes.append("fingers from the placement's finger distance d(t), stopped at the box")
    qpos = np.tile(m.qpos0, (len(t), 1))
    tool = np.zeros((len(t), 3))
    for k in range(len(t)):
        qpos[k, idx.qpos] = q[k]
        qpos[k, bq : bq + 7] = _box_qpos(T_W_B[k])
        d.qpos[:] = qpos[k]
        mujoco.mj_kinematics(m, d)
        T_W_G = _pose(d.site_xpos[site], d.site_xmat[site].reshape(3, 3))
        tool[k] = T_W_G[:3, 3]
        if finger_q is not None:
            for (adr, _), v in zip(fingers, np.asarray(finger_q)[trial, k]):
                qpos[k, adr] = v
            continue
        w = _contact_width(T_W_G, T_W_B[k], task)
        dv = max(d_ref[k], w) if w is not None else d_ref[k]
        for adr, travel in fingers:
            qpos[k, adr] = np.clip((task.gripper.open_width - dv) / 2, 0.0, travel)
    pts = np.vstack([T_W_S[:3, 3], T_WR[:3, 3], T_W_B[:, :3, 3], tool])
    pts = np.vstack([pts, pts[:1] + [0, 0, 0.6]])  # the arm stands up to ~0.6 m above its base
    u = T_WR[:3, 3] - T_W_S[:3, 3]
    a = np.radians(35.0)  # from the side of the base -> receptacle line, turned 35 deg towards the task
    fwd = np.array([[np.cos(a), -np.sin(a)], [np.sin(a), np.cos(a)]]) @ np.array([-u[1], u[0]])
    cam = _fit_camera(pts, fwd, elevation=-30.0)
    cam["distance"] *= 0.95
    cam["lookat"] = cam["lookat"] + 0.15 * np.array([u[0], u[1], 0.0])  # the task is what matters
    ok = bool(np.asarray(rep.success)[trial])
    title = f"replay trial {trial}: {'seated' if ok else 'NOT seated'}"
    return Clip("replay", trial, f"trial {trial}", m, t, qpos, cam, [], title, notes)


# -- demonstration ---------------------------------------------------------------------------------------


def _filtered_pose(run: Run, rec, trial: int, T_WR: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(t, T_W_G, d_G) of a recording from the filter stage: T_R_G through the scene's {R}."""
    run.need("filter", f"recording {trial} ('{rec.trial}') has no ground truth, so the filtered pose is needed")
    trajs = run.load("filter", "trajectories")
    match = [tr for tr in trajs if tr.trial == rec.trial]
    if match:
        tr = match[0]
    elif trial < len(trajs):
        tr = trajs[trial]
    else:
        raise ViewError(
            f"{run.path / 'artefacts' / 'filter'}: no trajectory for recording {trial} ('{rec.trial}'); "
            f"it has {len(trajs)}: {[x.trial for x in trajs]}"
        )
    valid = np.asarray(tr.valid, bool)
    if not valid.any():
        raise ViewError(f"{run.path / 'artefacts' / 'filter'}: trajectory '{tr.trial}' has no valid pose")
    # hold the last valid pose across gaps too long to fill (first valid one before the first)
    k = np.maximum.accumulate(np.where(valid, np.arange(len(valid)), -1))
    k[k < 0] = np.flatnonzero(valid)[0]
    T_R_G = np.tile(np.eye(4), (len(k), 1, 1))
    T_R_G[:, :3, :3] = np.asarray(tr.R_R_G)[k]
    T_R_G[:, :3, 3] = np.asarray(tr.p_R_G)[k]
    return np.asarray(tr.t, float), T_WR @ T_R_G, np.asarray(tr.d_G, float)[k]


def _box_from_grasp(T_W_G: np.ndarray, d_G: np.ndarray, task, T_WR: np.ndarray) -> np.ndarray:
    """Box poses (K, 4, 4) when no truth exists: rigid in the closed gripper, resting otherwise."""
    T_G_B = _pose([0.0, 0.0, task.grasp_height], np.diag([1.0, -1.0, -1.0]))
    held = d_G < task.part_width + 0.004
    bx, by, byaw = task.part_start
    T = np.tile(T_WR @ _pose([bx, by, box_rest_z_R(task)], rot_z(byaw)), (len(d_G), 1, 1))
    if not held.any():
        return T
    i0 = int(np.flatnonzero(held)[0])
    last = T_W_G[i0] @ T_G_B
    for k in range(len(d_G)):
        if held[k]:
            last = T_W_G[k] @ T_G_B
        T[k] = last if k >= i0 else T_W_G[i0] @ T_G_B
    return T


def demo_clip(run_dir: str | Path, trial: int = 0) -> Clip:

    run = Run(run_dir)
    run.need("demos", "run the pipeline's demos stage first")
    recs = run.load("demos", "recordings")
    _check_trial(trial, len(recs), "demonstration", run.path / "artefacts" / "demos")
    rec = recs[trial]
    task = run.section("demos", "task", task_config)
    markers = run.section("demos", "markers", MarkersConfig)
    T_WR = T_W_R(task)
    truth = rec.truth or {}
    notes = []
    if "T_W_G" in truth and "d_G" in truth:
        T_W_G = np.asarray(truth["T_W_G"], float)
        d_G = np.asarray(truth["d_G"], float)
        t = np.asarray(truth.get("t", rec.t), float)
        if "T_W_B" in truth:
            T_W_B = np.asarray(truth["T_W_B"], float)
        else:
            T_W_B = _box_from_grasp(T_W_G, d_G, task, T_WR)
            notes.append("box estimated from the grasp (the truth has no box pose)")
        source = "ground truth"
    else:
        t, T_W_G, d_G = _filtered_pose(run, rec, trial, T_WR)
        T_W_B = _box_from_grasp(T_W_G, d_G, task, T_WR)
        notes += [
            "gripper from the filtered T_R_G mapped through the scene's {R} (no ground truth)",
            "box estimated from the grasp (rigid in the closed gripper)",
        ]
        source = "filtered"
    if not (len(t) == len(T_W_G) == len(d_G) == len(T_W_B)):
        raise ViewError(
            f"recording {trial} ('{rec.trial}'): t, T_W_G, d_G and the box pose differ in length "
            f"({len(t)}, {len(T_W_G)}, {len(d_G)}, {len(T_W_B)})"
        )
    spec = build_scene(task, markers)
    hand = add_hand(spec, task, markers)
    _dress(spec)
    m = spec.compile()
    qadr = np.array([m.jnt_qposadr[m.joint(j).id] for j in hand.joints])
    bq = int(m.jnt_qposadr[m.joint("box_free").id])
    qpos = np.tile(m.qpos0, (len(t), 1))
    qpos[:, qadr] = hand_ctrl(T_W_G, hand.p0)
    qpos[:, bq : bq + 7] = _box_qpos(T_W_B)
    for j in hand.gripper.finger_joints:
        adr, travel = _finger_travel(m, j)
        qpos[:, adr] = np.clip((task.gripper.open_width - d_G) / 2, 0.0, travel)
    status = [f"d = {v * 1e3:5.1f} mm" for v in d_G]
    if {"phase_names", "phase_t0", "phase_t1"} <= set(truth):
        names, t0, t1 = (np.asarray(truth[k]) for k in ("phase_names", "phase_t0", "phase_t1"))
        for k, tk in enumerate(t):
            inside = np.flatnonzero((t0 <= tk) & (tk < t1))
            if inside.size:
                status[k] += f"  {names[inside[0]]}"
    pts = np.vstack([T_WR[:3, 3], T_W_G[:, :3, 3], T_W_B[:, :3, 3]])
    cam = _fit_camera(pts, np.array([0.55, 1.0]), elevation=-32.0)
    title = f"demo {trial} ({rec.trial}, {source})"
    return Clip("demo", trial, rec.trial, m, t, qpos, cam, status, title, notes)
