"""The replay's gripper command from the reference finger distance d(t): when the grasp closes and opens
(a hysteresis on d), how fast the fingers move, how the squeeze builds up, and the payload weight's fade."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from lfd.sim.config import ReplayConfig

if TYPE_CHECKING:
    from lfd.sim.plan import ReplayPlan


def grasp_state(d: np.ndarray, close_below: float, open_above: float) -> np.ndarray:
    """(n,) bool: the gripper is closed. It closes when d falls below ``close_below`` and opens when d
    rises above ``open_above``, and keeps its state in between (a reference that wobbles around
    one threshold does not make it chatter)."""
    out = np.zeros(len(d), bool)
    closed = False
    for k, v in enumerate(np.asarray(d, float).tolist()):
        if closed and v > open_above:
            closed = False
        elif not closed and v < close_below:
            closed = True
        out[k] = closed
    return out


def finger_command(target: np.ndarray, contact: float, free_step: float, squeeze_step: float) -> np.ndarray:
    """target (n,) finger travel -> the command: it moves at most ``free_step`` per sample below the
    travel ``contact`` where the pads meet the box (free motion at the gripper's speed) and at most
    ``squeeze_step`` beyond it (the squeeze builds up over a short time instead of a force step)."""
    out = np.empty(len(target))
    v = float(target[0]) if len(target) else 0.0
    for k, x in enumerate(np.asarray(target, float).tolist()):
        step = squeeze_step if v > contact or (v == contact and x > v) else free_step
        dv = min(max(x - v, -step), step)
        if v < contact < v + dv or v + dv < contact < v:  # crossing the box surface: stop there first
            dv = contact - v
        v += dv
        out[k] = v
    return out


def grasp_levels(box: float, open_width: float, cfg: ReplayConfig) -> tuple[float, float]:
    """(close below, open above) finger distances of the grasp hysteresis (``replay.grasp_level`` /
    ``release_level`` of the way from the box width to the open width)."""
    return box + cfg.grasp_level * (open_width - box), box + cfg.release_level * (open_width - box)


def gripper_schedule(plan: ReplayPlan, t_ctrl: np.ndarray, open_width: float, travel: float):
    """(grip ctrl (n,), payload weight in [0, 1] (n,)) from the reference finger distance.

    d(t) is a regression (GMR): it can dip below the box width, overshoot the opening, and it smooths
    the demonstrations' quick closing into a slow ramp. The command is physical: d is limited to
    [0, open_width]; the grasp closes when d crosses ``replay.grasp_level`` of the way to the box (half
    way by default: the demonstrations' median closing time) and opens with hysteresis
    (:func:`grasp_state`); while grasping the finger target is the box width minus ``grip_squeeze``
    whatever d does. Each finger moves at most at ``replay.finger_speed`` until its pad reaches the
    box, then squeezes over ``replay.squeeze_s``; the command starts early by the time the fingers
    need for half their way to the box, so the fingers are half closed when the reference is.
    """
    r, task = plan.replay, plan.task
    d = np.clip(np.interp(t_ctrl, plan.t, plan.d), 0.0, open_width)
    grasp = grasp_state(d, *grasp_levels(task.part_width, open_width, r))
    contact = (open_width - task.part_width) / 2
    lead = min(int(round(contact / 2 / r.finger_speed / r.timestep)), len(grasp) - 1)
    if lead > 0:
        grasp = np.r_[grasp[lead:], np.repeat(grasp[-1:], lead)]
    d_cmd = np.where(grasp, task.part_width - r.grip_squeeze, d)
    target = np.clip((open_width - d_cmd) / 2, 0.0, travel)
    # free motion at most at the gripper's speed (a jump to 'closed' would hit the box at ~0.5 m/s);
    # at the box the grip force builds up over squeeze_s (a force step makes the pads' edges dig in)
    ctrl = finger_command(
        target, contact, r.finger_speed * r.timestep, max(travel - contact, 0.0) / r.squeeze_s * r.timestep
    )
    w = max(1, int(round(r.payload_ramp_s / r.timestep)))
    kernel = np.ones(w) / w
    held = np.convolve(np.pad(grasp.astype(float), (w - 1, 0), mode="edge"), kernel, mode="valid")
    return ctrl, held
