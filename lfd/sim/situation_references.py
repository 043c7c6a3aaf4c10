"""The reference each situation's trial follows (``lfd.sim.situations`` runs them): the oracle moved
rigidly by the box's offset over the carry, a TP-GMM regenerated for the observed frames, the box the
plan expects, and the joint reference re-solved per trial at the calibrated base (``Resolver``).
"""

from __future__ import annotations

import dataclasses

import numpy as np

from lfd import registry
from lfd.errors import InputError
from lfd.geometry import se3_inv, so3_exp, so3_log
from lfd.kinematics.costs import make_cost
from lfd.kinematics.robot import load_robot
from lfd.sim.gripper_command import grasp_levels, grasp_state
from lfd.sim.held_start import grasp_held_start, seat_held_start
from lfd.sim.situation_frames import TrialSituation, box_frame
from lfd.stats.tpgmm_model import TPGMM
from lfd.types import Reference


def _power(D: np.ndarray, w: np.ndarray) -> np.ndarray:
    """(T, 4, 4) the rigid move D scaled by w in [0, 1] (rotation exp(w log), translation w b)."""
    out = np.tile(np.eye(4), (len(w), 1, 1))
    out[:, :3, :3] = so3_exp(w[:, None] * so3_log(D[:3, :3])[None])
    out[:, :3, 3] = w[:, None] * D[:3, 3][None]
    return out


def carry_window(reference, task, replay) -> tuple[float, float] | None:
    """(grasp, release) times of the reference's finger distance (the replay's hysteresis levels)."""
    d = np.clip(np.asarray(reference.d, float), 0.0, task.gripper.open_width)
    closed = np.flatnonzero(grasp_state(d, *grasp_levels(task.part_width, task.gripper.open_width, replay)))
    return None if closed.size == 0 else (float(reference.t[closed[0]]), float(reference.t[closed[-1]]))


def oracle_reference(reference: Reference, D: np.ndarray, task, replay) -> Reference:
    """The mean moved by D (the observed box's move from its nominal start) until the grasp, by a weight
    falling smoothly from 1 to 0 over the first half of the carry, unmoved in {R} from then on."""
    t = np.asarray(reference.t, float)
    win = carry_window(reference, task, replay)
    if win is None:
        w = np.ones(len(t))
    else:
        t0, t1 = win[0], win[0] + 0.5 * (win[1] - win[0])
        s = np.clip((t - t0) / max(t1 - t0, 1e-9), 0.0, 1.0)
        w = 1.0 - s * s * (3.0 - 2.0 * s)
    Dw = _power(D, w)
    p = np.einsum("tij,tj->ti", Dw[:, :3, :3], reference.p) + Dw[:, :3, 3]
    R = Dw[:, :3, :3] @ reference.R
    cov = np.array(reference.cov, float, copy=True)
    A = Dw[:, :3, :3]
    cov[:, :3, :] = A @ cov[:, :3, :]
    cov[:, :, :3] = cov[:, :, :3] @ np.swapaxes(A, 1, 2)
    return dataclasses.replace(reference, p=p, R=R, cov=cov)


class Regenerator:
    """:func:`lfd.stats.tpgmm.regenerate` for many frames on one time grid: the model and its frame-wise
    GMR (which do not depend on the frames) built once, each call only moves them and takes the product."""

    def __init__(self, gmm: dict, t: np.ndarray):
        self.names = [str(n) for n in gmm["frames"]]
        self.model = TPGMM.from_arrays(gmm)
        self.t = np.asarray(t, np.float64)
        self.local = self.model.local_gmr(self.t)

    def __call__(self, frames: dict[str, np.ndarray]):
        missing = [n for n in self.names if n not in frames]
        if missing:
            raise InputError(
                f"tpgmm: frames {', '.join(missing)} not given; the model was fitted in {', '.join(self.names)}"
            )
        return self.model.predict(self.t, np.stack([np.asarray(frames[n], float) for n in self.names]), self.local)


def expected_box(cfg, placement, fallback: np.ndarray) -> np.ndarray:
    """(4, 4) the box the nominal plan grasps: the start its planned grasp and release seat exactly
    (:func:`lfd.sim.held_start.seat_held_start`; the robot's own plan, no truth), else centred under the planned
    grasp, else ``fallback`` [x, y, yaw] (a plan that never closes)."""
    args = (placement.t, placement.q, placement.d, placement.T_R_S, cfg.task, cfg.robot)
    start = seat_held_start(*args, cfg.replay)
    if start is None:
        start = grasp_held_start(*args, cfg.replay)
    return box_frame(cfg.task, fallback if start is None else start)


def reference_for(
    cfg,
    reference: Reference,
    regen: Regenerator | None,
    ts: TrialSituation,
    expected_B0: np.ndarray,
    follow: str | None,
):
    """The reference the trial follows for its observed frames (see the module doc); ``follow``:
    :func:`follows_box`; ``expected_B0``: :func:`expected_box`."""
    if follow == "regenerated":
        p, R, d, cov = regen({"B0": ts.B0_obs, "R": np.eye(4)})
        return dataclasses.replace(reference, p=p, R=R, d=d, cov=cov)
    if follow == "moved":
        return oracle_reference(reference, ts.B0_obs @ se3_inv(expected_B0), cfg.task, cfg.replay)
    return reference


class Resolver:
    """PMP at the trials' bases, warm-started; feasibility as the placement stage judges a base.
    :meth:`many` re-solves every trial in one batched solve (candidate i: trial i's base and reference),
    the price of a small sweep instead of one solve per trial."""

    def __init__(self, cfg, q_init: np.ndarray):
        self.robot = load_robot(cfg.robot)
        self.cost = make_cost(cfg.cost, self.robot)
        self.solver = registry.build("solver", cfg.solver)
        P = registry.build("base_optimiser", cfg.base_optimiser).params
        self.err_pos_max, self.err_rot_max = P.err_pos_max, P.err_rot_max
        self.q_init = np.asarray(q_init, float)

    def _verdicts(self, sol, n: int) -> list[tuple[np.ndarray, str, dict]]:
        """(q, reason, errors) of the solution's first n candidates."""
        e_p, e_r = sol.error_max(self.solver.params.transient_s)
        out = []
        for b in range(n):
            ok_track = bool(np.isfinite(e_p[b]) and e_p[b] <= self.err_pos_max and e_r[b] <= self.err_rot_max)
            reason = "ok" if ok_track and not sol.limit_hit[b] else ("tracking" if not ok_track else "limits")
            out.append(
                (
                    sol.q[b],
                    reason,
                    {"track_err_mm_max": float(e_p[b] * 1e3), "track_err_deg_max": float(np.degrees(e_r[b]))},
                )
            )
        return out

    def __call__(self, reference, T_R_S: np.ndarray) -> tuple[np.ndarray, str, dict]:
        """(q (T, 7), reason 'ok' / 'tracking' / 'limits', errors)."""
        B = 2 if self.solver.params.compile else 1  # a compiled step specialises B = 1
        sol = self.solver.solve(
            self.robot, self.cost, np.repeat(np.asarray(T_R_S, float)[None], B, 0), reference, q_init=self.q_init
        )
        return self._verdicts(sol, 1)[0]

    def many(self, references: list, bases: list) -> list[tuple[np.ndarray, str, dict]]:
        """:meth:`__call__` for every (reference, base) pair, in one solve; one per pair where the step is
        compiled (it takes one reference for its batch)."""
        if self.solver.params.compile or len(bases) == 1:
            return [self(r, T) for r, T in zip(references, bases)]
        sol = self.solver.solve(
            self.robot, self.cost, np.stack([np.asarray(T, float) for T in bases]), list(references), q_init=self.q_init
        )
        return self._verdicts(sol, len(bases))
