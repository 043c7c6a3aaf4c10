"""The demonstrations' statistics on the control clock, for controllers that read them (``needs_demo``).

:func:`demo_schedule` moves what the regressor stage produced onto the controller's clock and frames:

- ``cov_E`` (n, 6, 6): the covariance of the tool pose [p, r] in the reference tool frame {E}
  ({G} is at {E}); the regressor's position block is in {R} (rotated by R_R_G(t)^T), its rotation
  block is already a body-side perturbation R(t) exp(r) (``lfd.types.Reference``);
- ``wrench_S`` (n, 6): the demonstrations' mean wrench on {R} ([F N, M N*m], about {R}'s origin),
  moved to the reference tool point (M_E = M_R - p_R_E x F) and rotated into {S} with the base the
  controller believes in: the wrench the tool must apply for {R} to feel what the person made it feel
  (the held box's weight is the payload term's, as in the demonstrations the hand carried it).

The helpers :func:`dilate` and :func:`erode` bound a schedule's rate: a dilation rises before and falls
after what it bounds (never below it), an erosion the reverse (never above it).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass
class DemoSchedule:
    """On the control clock (n steps)."""

    cov_E: np.ndarray  # (n, 6, 6) [p m, r rad] in the reference tool frame
    wrench_S: np.ndarray | None  # (n, 6) the demonstrated wrench at the reference tool point in {S}, NaN-free


def _interp(t_q: np.ndarray, t: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Linear interpolation of y (T, ...) onto t_q, the ends held."""
    flat = y.reshape(len(t), -1)
    out = np.empty((len(t_q), flat.shape[1]))
    for j in range(flat.shape[1]):
        out[:, j] = np.interp(t_q, t, flat[:, j])
    return out.reshape((len(t_q),) + y.shape[1:])


def tool_frame_cov(R_R_G: np.ndarray, cov: np.ndarray) -> np.ndarray:
    """(T, 6, 6) covariance of [p, r] in {G} from the regressor's (T, 7, 7) [p in {R}, r body-side, d]."""
    T = len(cov)
    A = np.zeros((T, 6, 6))
    A[:, :3, :3] = np.swapaxes(R_R_G, 1, 2)
    A[:, 3:, 3:] = np.eye(3)
    return A @ cov[:, :6, :6] @ np.swapaxes(A, 1, 2)


def demo_schedule(
    t_ctrl: np.ndarray, pose: dict, wrench: dict | None, T_S_E: np.ndarray, T_S_R: np.ndarray
) -> DemoSchedule:
    """``pose`` = {t (T,), R (T, 3, 3) R_R_G, cov (T, 7, 7)} (the regressor's reference), ``wrench`` = {t (W,),
    mean (W, 6)} or None, ``T_S_E`` (n, 4, 4) the tool targets on the control clock, ``T_S_R`` (4, 4)
    the receptacle in the base the controller believes in."""
    t = np.asarray(pose["t"], float)
    cov_E = _interp(t_ctrl, t, tool_frame_cov(np.asarray(pose["R"], float), np.asarray(pose["cov"], float)))
    w_S = None
    if wrench is not None and wrench.get("mean") is not None:
        w = np.nan_to_num(np.asarray(wrench["mean"], float))  # no demonstration there: no force to press with
        w_R = _interp(t_ctrl, np.asarray(wrench["t"], float), w)
        inside = (t_ctrl >= wrench["t"][0]) & (t_ctrl <= wrench["t"][-1])
        w_R[~inside] = 0.0
        T_R_S = np.linalg.inv(T_S_R)
        p_R_E = T_S_E[:, :3, 3] @ T_R_S[:3, :3].T + T_R_S[:3, 3]
        m_E = w_R[:, 3:] - np.cross(p_R_E, w_R[:, :3])
        R_S_R = np.asarray(T_S_R, float)[:3, :3]
        w_S = np.concatenate([w_R[:, :3] @ R_S_R.T, m_E @ R_S_R.T], axis=1)
    return DemoSchedule(cov_E=cov_E, wrench_S=w_S)


def dilate(x: np.ndarray, step: float) -> np.ndarray:
    """The smallest y >= x (n, ...) along axis 0 with |y[i+1] - y[i]| <= step."""
    x = np.asarray(x, float)
    y = x.reshape(len(x), -1).copy()
    step = np.broadcast_to(np.asarray(step, float).reshape(-1), y.shape[1:])
    if not np.isfinite(y).all():  # numpy's maximum carries a NaN on along the clock
        for i in range(1, len(y)):
            np.maximum(y[i], y[i - 1] - step, out=y[i])
        for i in range(len(y) - 2, -1, -1):
            np.maximum(y[i], y[i + 1] - step, out=y[i])
        return y.reshape(x.shape)
    # one column at a time on plain floats (a schedule has ~10^4 steps: 7x faster than a numpy call per row)
    for j, s in enumerate(step.tolist()):
        c = y[:, j].tolist()
        for i in range(1, len(c)):
            v = c[i - 1] - s
            if v > c[i]:
                c[i] = v
        for i in range(len(c) - 2, -1, -1):
            v = c[i + 1] - s
            if v > c[i]:
                c[i] = v
        y[:, j] = c
    return y.reshape(x.shape)


def erode(x: np.ndarray, step: float) -> np.ndarray:
    """The largest y <= x along axis 0 with |y[i+1] - y[i]| <= step."""
    return -dilate(-np.asarray(x, float), step)
