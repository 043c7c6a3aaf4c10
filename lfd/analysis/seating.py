"""Where the reference puts the held part at the seating moment, against the true fixed part, and
where the replay put it, and the held part's offset in the robot's hand.

The seating moment of a demonstration is the end of its insertion (the start of ``settle``); on
the reference clock, the mean over the demonstrations (``lfd.analysis.phases``). There:

* ``gripper_bias``: the reference's gripper pose minus the demonstrations' true gripper pose
  (ground truth, in the true {R}): what filtering, the frame estimate and the regression add;
* ``held_bias``: the held part where the reference's gripper would hold it, the reference pose
  composed with each demonstration's true in-hand transform T_G_B, against the hole's centre (the
  origin of the true {R}); this is what the robot is asked to do;
* ``demos_held``: the demonstrations' own held part at that moment (how well the person seated it).

Positions in mm (x, y, z of {R}), yaw in deg folded into (-P/2, P/2] with P the task's
``yaw_period`` (the part looks the same every P: 90 deg for the square box); each a mean over the
demonstrations with a bootstrap 95% CI.
"""

from __future__ import annotations

import numpy as np

from lfd.analysis.bootstrap import bootstrap_ci


def fold_yaw_deg(R: np.ndarray, period_deg: float) -> np.ndarray:
    """Yaw (deg) of rotations (..., 3, 3) about z, folded into (-period/2, period/2] (a part that looks the
    same every ``period_deg``: the task's ``yaw_period``)."""
    yaw = np.degrees(np.arctan2(R[..., 1, 0], R[..., 0, 0]))
    half = period_deg / 2
    return -((-(yaw + half)) % period_deg) + half


def _nearest(t: np.ndarray, tq: float) -> int:
    return int(np.clip(np.searchsorted(t, tq), 0, len(t) - 1))


def _pose_stats(p: np.ndarray, yaw: np.ndarray) -> dict:
    return {**{f"{a}_mm": bootstrap_ci(p[:, i] * 1e3) for i, a in enumerate("xyz")}, "yaw_deg": bootstrap_ci(yaw)}


def seat_time(rec) -> float | None:
    """End of the insertion (start of ``settle``, else end of ``insert``) on the trial's clock."""
    names = [str(n) for n in rec.truth.get("phase_names", [])]
    for name, key in (("settle", "phase_t0"), ("insert", "phase_t1")):
        if name in names:
            return float(rec.truth[key][names.index(name)] - rec.t[0])
    return None


def seating_bias(recordings, reference, period_deg: float) -> dict | None:
    """The three poses at the seating moment (see the module doc; yaws folded by the part's symmetry
    ``period_deg``), or None without ground truth."""
    recs = [
        r
        for r in recordings
        if {"T_R_G", "T_W_B", "T_W_R", "t"} <= set(getattr(r, "truth", {}) or {}) and seat_time(r) is not None
    ]
    if not recs or reference is None:
        return None
    ts = np.array([seat_time(r) for r in recs])
    t_seat = float(ts.mean())
    tr = np.asarray(reference.t, float)
    k = _nearest(tr, t_seat)
    T_ref = np.eye(4)
    T_ref[:3, :3] = reference.R[k]
    T_ref[:3, 3] = [np.interp(t_seat, tr, reference.p[:, j]) for j in range(3)]
    G, B, H = [], [], []
    for r, t_i in zip(recs, ts):
        tt = np.asarray(r.truth["t"], float) - float(r.t[0])
        i = _nearest(tt, t_i)
        T_R_G = np.asarray(r.truth["T_R_G"][i], float)
        T_W_R = np.asarray(r.truth["T_W_R"], float)
        T_W_B = np.asarray(r.truth["T_W_B"][i], float)
        T_R_B = np.linalg.inv(T_W_R) @ T_W_B
        G.append(T_R_G)
        B.append(T_R_B)
        H.append(np.linalg.inv(T_R_G) @ T_R_B)  # in-hand transform T_G_B
    G, B, H = np.array(G), np.array(B), np.array(H)
    pred = T_ref[None] @ H  # the held part where the reference's gripper would hold it
    dG_yaw = fold_yaw_deg(np.swapaxes(G[:, :3, :3], -1, -2) @ T_ref[None, :3, :3], period_deg)
    return {
        "t_seat_s": t_seat,
        "t_seat_demos_s": ts.tolist(),
        "n_demos": len(recs),
        "gripper_bias": _pose_stats(T_ref[None, :3, 3] - G[:, :3, 3], dG_yaw),
        "held_bias": _pose_stats(pred[:, :3, 3], fold_yaw_deg(pred[:, :3, :3], period_deg)),
        "demos_held": _pose_stats(B[:, :3, 3], fold_yaw_deg(B[:, :3, :3], period_deg)),
        "in_hand_T_G_B": H.mean(0).tolist(),
    }


def carry_index(box_z: np.ndarray, lifted_m: float = 0.01) -> np.ndarray:
    """Per trial (N, T) -> (N,) the log sample where the held part is highest (carried in the hand), or -1
    where it never rose ``lifted_m`` above where it started."""
    z = np.asarray(box_z, float)
    k = np.nanargmax(z, axis=1)
    rise = z[np.arange(len(z)), k] - z[:, 0]
    return np.where(rise >= lifted_m, k, -1)


def in_hand_offsets(T_R_E: np.ndarray, T_R_B: np.ndarray, T_G_B_demo: np.ndarray | None, period_deg: float) -> dict:
    """Per trial (N, 4, 4) tool and held-part poses in {R} at the carry moment -> the part's offset in the
    hand against the demonstrations' in-hand transform (identity-free: the part where the demos held
    it, ``T_R_E T_G_B_demo``), in {R}'s axes: ``{"x_mm", "y_mm", "yaw_deg"}`` lists (NaN: not lifted;
    the yaw folded by the part's symmetry ``period_deg``)."""
    H = np.eye(4) if T_G_B_demo is None else np.asarray(T_G_B_demo, float)
    expect = T_R_E @ H[None]
    d = (T_R_B[:, :3, 3] - expect[:, :3, 3]) * 1e3
    yaw = fold_yaw_deg(np.swapaxes(expect[:, :3, :3], -1, -2) @ T_R_B[:, :3, :3], period_deg)
    return {"x_mm": d[:, 0], "y_mm": d[:, 1], "yaw_deg": yaw}
