"""How each replay trial inserted the box: when it was seated, how hard it pressed, how its wrench
matched the demonstrations' once aligned; and those numbers summarised over the trials.

Per trial, from the replay's own log (the same for every engine and adaptation policy):

* ``seated_at_s``: the first log sample from which the box stays seated to the end of the trial, by
  the success test's pose criteria (``lfd.sim.success.seated_poses``: position, height, tilt; the
  gripper's release is not logged per sample, it is tested at the end only); on the trial's clock.
  ``time_to_seat_s`` is the same time after the reference's release (the moment the gripper schedule
  opens on the reference clock; negative: seated while still held); None when it never stays seated;
* ``peak_force_N``: the largest |F| of the sensed wrench at {R}. The sensor carries the receptacle, so
  this is the box's contact force on the receptacle (after the sensor's filter, on the log clock);
* ``wrench_rmse_dtw``: the RMSE of each wrench axis against the demonstrations' mean after dynamic time
  warping onto the reference clock (``lfd.analysis.alignment.dtw_onto``), so a trial that held its
  clock or jammed for a while is compared phase for phase, not sample for sample.

The summary gives each one's mean (and the seated trials' median time) with a bootstrap 95% CI
(``lfd.analysis.bootstrap``).
"""

from __future__ import annotations

import numpy as np

from lfd.analysis.alignment import dtw_onto
from lfd.analysis.bootstrap import bootstrap_ci
from lfd.geometry import quat_to_matrix
from lfd.sim.success import seated_poses


def seat_index(box_pose: np.ndarray, crit) -> np.ndarray:
    """(N, T, 7) box poses [x y z qw qx qy qz] in {R} -> (N,) the first log sample from which every later
    one is seated (the pose criteria), -1 where the last one is not."""
    bp = np.asarray(box_pose, float)
    ok = seated_poses(
        bp[..., :3], quat_to_matrix(bp[..., 3:].reshape(-1, 4), "wxyz").reshape(bp.shape[:-1] + (3, 3)), crit
    )
    T = ok.shape[1]
    # the last unseated sample + 1; a trial seated throughout starts at 0
    last_bad = np.where(~ok.all(axis=1), T - 1 - np.argmax(~ok[:, ::-1], axis=1), -1)
    return np.where(ok[:, -1], last_bad + 1, -1)


def seat_times(t: np.ndarray, box_pose: np.ndarray, crit) -> np.ndarray:
    """(N,) when each trial's box is seated for good, s on the log clock ``t`` (NaN: never)."""
    k = seat_index(box_pose, crit)
    return np.where(k >= 0, np.asarray(t, float)[np.maximum(k, 0)], np.nan)


def peak_force(wrench: np.ndarray) -> np.ndarray:
    """(N,) the largest |F| of each trial's sensed wrench (N, T, 6), N (NaN samples ignored)."""
    return np.nanmax(np.linalg.norm(np.asarray(wrench, float)[..., :3], axis=-1), axis=-1)


def dtw_rmse(t_demo, W_demo, t_rep, W_rep) -> np.ndarray:
    """(N, 6) per-trial RMSE of each axis against the demonstrations' mean after warping the trial onto
    the reference clock (NaN where the demonstrations' mean is)."""
    t_demo, W_demo = np.asarray(t_demo, float), np.asarray(W_demo, float)
    out = np.empty((len(W_rep), 6))
    for i, w in enumerate(np.asarray(W_rep, float)):
        d = dtw_onto(t_demo, W_demo, np.asarray(t_rep, float), w) - W_demo
        with np.errstate(invalid="ignore"):
            out[i] = np.sqrt(np.nanmean(d**2, axis=0))
    return out


def _num(x) -> float | None:
    return None if x is None or not np.isfinite(x) else float(x)


def insertion_metrics(
    t, box_pose, wrench, success, interventions, crit, t_release: float | None, t_demo=None, W_demo=None
) -> tuple[list[dict], dict]:
    """(per-trial records, summary over the trials): see the module doc. ``t_release``: the reference's
    release time (None: the reference never closes the gripper); ``t_demo``, ``W_demo``: the
    demonstrations' mean wrench (None: no haptic comparison)."""
    seated = seat_times(t, box_pose, crit)
    after = seated - t_release if t_release is not None else np.full(len(seated), np.nan)
    peak = peak_force(wrench)
    rmse = dtw_rmse(t_demo, W_demo, t, wrench) if W_demo is not None else None
    trials = []
    for i in range(len(seated)):
        d = {"seated_at_s": _num(seated[i]), "time_to_seat_s": _num(after[i]), "peak_force_N": float(peak[i])}
        if rmse is not None:
            d["wrench_rmse_dtw"] = {
                "force_N": rmse[i, :3].tolist(),
                "torque_Nm": rmse[i, 3:].tolist(),
                "force_norm_N": float(np.linalg.norm(rmse[i, :3])),
            }
        trials.append(d)
    ok = np.isfinite(seated)
    summary = {
        "seated_for_good": int(ok.sum()),
        "seated_at_end": int(np.asarray(success, bool).sum()),
        "reference_release_s": t_release,
        "time_to_seat_s": bootstrap_ci(after[ok]),
        "time_to_seat_s_median": bootstrap_ci(after[ok], stat=np.median),
        "peak_force_N": bootstrap_ci(peak),
        "peak_force_N_max": float(np.nanmax(peak)) if len(peak) else None,
        "interventions": bootstrap_ci(np.asarray(interventions, float)),
        "wrench_rmse_dtw_force_N": None if rmse is None else bootstrap_ci(np.linalg.norm(rmse[:, :3], axis=1)),
        "wrench_rmse_dtw_torque_Nm": None if rmse is None else bootstrap_ci(np.linalg.norm(rmse[:, 3:], axis=1)),
        "criteria": "time to seat: the held part's pose within the success test's position, height and tilt tolerances "
        "from then to the end, after the reference's release; peak force: max |F| at {R}; "
        "wrench RMSE: per trial after DTW onto the demonstrations' mean, norm over the axes; "
        "intervals: bootstrap 95% over trials",
    }
    return trials, summary
