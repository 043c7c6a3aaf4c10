"""Where the reference puts the box at the seating moment, against the true receptacle, and where
the replay put it, and the box's offset in the robot's hand.

The seating moment of a demonstration is the end of its insertion (the start of ``settle``); on
the reference clock, the mean over the demonstrations (``lfd.analysis.phases``). There:

* ``gripper_bias``: the reference's gripper pose minus the demonstrations' true gripper pose
  (ground truth, in the true {R}): what filtering, the frame estimate and the regression add;
* ``box_bias``: the box where the reference's gripper would hold it, the reference pose composed
  with each demonstration's true in-hand transform T_G_B, against the receptacle's centre (the
  origin of the true {R}); this is what the robot is asked to do;
* ``demos_box``: the demonstrations' own box at that moment (how well the person seated it).

Positions in mm (x, y, z of {R}), yaw in deg folded into (-45, 45] (the square box looks the same
every 90 deg); each a mean over the demonstrations with a bootstrap 95% CI.
"""

from __future__ import annotations

import numpy as np

from lfd.analysis.bootstrap import bootstrap_ci


def fold_yaw_deg(R: np.ndarray) -> np.ndarray:
    """Yaw (deg) of rotations (..., 3, 3) about z, folded into (-45, 45]."""
    yaw = np.degrees(np.arctan2(R[..., 1, 0], R[..., 0, 0]))
    return -((-(yaw + 45.0)) % 90.0) + 45.0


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


def seating_bias(recordings, reference) -> dict | None:
    """The three poses at the seating moment (see the module doc), or None without ground truth."""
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
    pred = T_ref[None] @ H  # the box where the reference's gripper would hold it
    dG_yaw = fold_yaw_deg(np.swapaxes(G[:, :3, :3], -1, -2) @ T_ref[None, :3, :3])
    return {
        "t_seat_s": t_seat,
        "t_seat_demos_s": ts.tolist(),
        "n_demos": len(recs),
        "gripper_bias": _pose_stats(T_ref[None, :3, 3] - G[:, :3, 3], dG_yaw),
        "box_bias": _pose_stats(pred[:, :3, 3], fold_yaw_deg(pred[:, :3, :3])),
        "demos_box": _pose_stats(B[:, :3, 3], fold_yaw_deg(B[:, :3, :3])),
        "in_hand_T_G_B": H.mean(0).tolist(),
    }


def carry_index(box_z: np.ndarray, lifted_m: float = 0.01) -> np.ndarray:
    """Per trial (N, T) -> (N,) the log sample where the box is highest (carried in the hand), or -1
    where it never rose ``lifted_m`` above where it started."""
    z = np.asarray(box_z, float)
    k = np.nanargmax(z, axis=1)
    rise = z[np.arange(len(z)), k] - z[:, 0]
    return np.where(rise >= lifted_m, k, -1)


def in_hand_offsets(T_R_E: np.ndarray, T_R_B: np.ndarray, T_G_B_demo: np.ndarray | None) -> dict:
    """Per trial (N, 4, 4) tool and box poses in {R} at the carry moment -> the box's offset in the
    hand against the demonstrations' in-hand transform (identity-free: the box where the demos held
    it, ``T_R_E T_G_B_demo``), in {R}'s axes: ``{"x_mm", "y_mm", "yaw_deg"}`` lists (NaN: not lifted)."""
    H = np.eye(4) if T_G_B_demo is None else np.asarray(T_G_B_demo, float)
    expect = T_R_E @ H[None]
    d = (T_R_B[:, :3, 3] - expect[:, :3, 3]) * 1e3
    yaw = fold_yaw_deg(np.swapaxes(expect[:, :3, :3], -1, -2) @ T_R_B[:, :3, :3])
    return {"x_mm": d[:, 0], "y_mm": d[:, 1], "yaw_deg": yaw}
