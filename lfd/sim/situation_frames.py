"""The situations of a situated replay, drawn and seen (``lfd.sim.situations`` runs them): the held and
fixed parts' moves drawn per trial, the box at rest as a frame in {R}, and each trial's true and
mocap-observed frames (markers with noise, one rigid fit) in the trial's {R}.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from lfd import registry
from lfd.geometry import rot_z, se3_inv
from lfd.mocap.frames import fit_static
from lfd.sim.config import Situations
from lfd.world.scene import T_W_R, box_rest_z_R
from lfd.world.situations import Situation


def draw_situations(cfg: Situations, n: int, rng: np.random.Generator) -> list[Situation]:
    """n situations at the configured magnitudes: directions uniform, yaw signs +-1 (4 draws per trial)."""
    u = rng.uniform(0.0, 1.0, (n, 4))
    out = []
    for a, sa, b, sb in u:
        yb = np.radians(cfg.held_yaw_deg) * (1.0 if sa < 0.5 else -1.0)
        yr = np.radians(cfg.fixed_yaw_deg) * (1.0 if sb < 0.5 else -1.0)
        ang_b, ang_r = 2 * np.pi * a, 2 * np.pi * b
        out.append(
            Situation(
                held=(cfg.held_mm * 1e-3 * np.cos(ang_b), cfg.held_mm * 1e-3 * np.sin(ang_b), float(yb)),
                fixed=(
                    cfg.fixed_mm * 1e-3 * np.cos(ang_r),
                    cfg.fixed_mm * 1e-3 * np.sin(ang_r),
                    float(yr),
                ),
            )
        )
    return out


def box_frame(task, xy_yaw) -> np.ndarray:
    """(4, 4) the box at rest at [x, y, yaw] in {R}."""
    T = np.eye(4)
    T[:3, :3] = rot_z(float(xy_yaw[2]))
    T[:3, 3] = [xy_yaw[0], xy_yaw[1], box_rest_z_R(task)]
    return T


def planar(T: np.ndarray) -> np.ndarray:
    """[x, y, yaw] of a pose whose z axis is vertical."""
    return np.array([T[0, 3], T[1, 3], np.arctan2(T[1, 0], T[0, 0])])


def observe(X: np.ndarray, T_W: np.ndarray, n_frames: int, noise: float, rng: np.random.Generator, name: str):
    """The mocap's estimate of a body at rest at T_W: layout X (M, 3) seen n_frames times with white noise."""
    Y = X @ T_W[:3, :3].T + T_W[:3, 3]
    Y = Y[None] + noise * rng.standard_normal((n_frames,) + Y.shape)
    return fit_static(X, Y, name)[0]


@dataclasses.dataclass
class TrialSituation:
    """One trial's situation, truth and observation, all in the trial's {R} (the moved receptacle's)."""

    situation: Situation
    box_start: np.ndarray  # (3,) true undisplaced box start [x, y, yaw] (the trial's displacement adds to it)
    B0_true: np.ndarray  # (4, 4) the true box at rest (displacement included)
    B0_obs: np.ndarray  # (4, 4) the mocap's estimate of it, in the observed {R}
    T_R_S_true: np.ndarray  # (4, 4) the simulated robot's base
    T_R_S_est: np.ndarray  # (4, 4) the controller's estimate


def frames_for(
    cfg,
    plan,
    cal_T_R_S: np.ndarray,
    sit: Situation,
    disp: np.ndarray,
    rng: np.random.Generator,
    sc: Situations | None = None,
) -> TrialSituation:
    """Truth and mocap estimate of one trial's frames (see the module doc); ``sc``: the situations section
    (None: cfg.replay.situations)."""
    sc = sc or cfg.replay.situations
    task = plan.task
    T_WR0 = T_W_R(task)
    T_WR1 = sit.T_W_R(T_WR0)
    M = se3_inv(T_WR0) @ T_WR1  # the receptacle's move, in the nominal {R}
    nominal = np.asarray(task.part_start if plan.box_start is None else plan.box_start, float)
    start_R0 = nominal + np.asarray(sit.held, float)
    T_R1_B = se3_inv(M) @ box_frame(task, start_R0)  # the table-fixed box, seen from the moved receptacle
    box_start = planar(T_R1_B)
    B0_true = box_frame(task, box_start + np.asarray(disp, float))
    B0_seen = B0_true if sc.observe_displacement else box_frame(task, box_start)  # what is in front of the mocap
    T_R_S_true = se3_inv(M) @ se3_inv(T_WR0) @ plan.T_W_S_true
    if not sc.observe:
        return TrialSituation(sit, box_start, B0_true, B0_seen, T_R_S_true, se3_inv(M) @ cal_T_R_S)
    # the synthetic demonstrations' mocap, else (recorded demonstrations) that model's defaults
    mocap = cfg.demos if cfg.demos.name == "synthetic" else registry.get("demos", "synthetic").params.model_construct()
    noise = sc.marker_noise if sc.marker_noise is not None else mocap.marker_noise
    hz = sc.mocap_hz if sc.mocap_hz is not None else mocap.mocap_hz
    n = max(int(round(sc.observe_s * hz)), 1)
    mk = cfg.markers
    T_WR1_obs = observe(mk.receptacle_points(), T_WR1, n, noise, rng, "replay.situations: receptacle")
    B0_obs = B0_seen
    if mk.box_names:
        T_WB_obs = observe(mk.box_points(), T_WR1 @ B0_seen, n, noise, rng, "replay.situations: box at rest")
        B0_obs = se3_inv(T_WR1_obs) @ T_WB_obs
    M_obs = se3_inv(T_WR0) @ T_WR1_obs
    return TrialSituation(sit, box_start, B0_true, B0_obs, T_R_S_true, se3_inv(M_obs) @ cal_T_R_S)
