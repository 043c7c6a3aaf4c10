"""A small marker-data generator for the filter's tests and benchmark (not the synthetic world).

A smooth, demonstration-like gripper motion in {R} (reach the box, grasp, lift, carry, insert,
release, retreat; pointing down with a slow wobble), markers placed from a ``MarkersConfig``,
Gaussian noise and dropouts (independent or in bursts). Ground truth goes into
``MarkerRecording.truth`` with the keys the synthetic world uses (t, T_W_G, T_W_R, T_R_G, d_G).
The full synthetic world (scene, contacts, wrench) is ``lfd.synth``.
"""

from __future__ import annotations

import numpy as np

from lfd.geometry import rot_x, rot_y, rot_z, se3_from_Rp, transform_points
from lfd.types import MarkerRecording


def _minjerk(s):
    s = np.clip(s, 0, 1)
    return s**3 * (10 - 15 * s + 6 * s * s)


def demo_motion(t: np.ndarray, phase: float = 0.0):
    """(T_R_G (N,4,4), d_G (N,)) for times t in [0, t_end]: a pick-and-insert."""
    dur = t[-1] - t[0] if t[-1] > t[0] else 1.0
    u = (t - t[0]) / dur
    way = np.array(
        [
            [-0.25, 0.10, 0.15],
            [-0.25, 0.10, 0.025],
            [-0.25, 0.10, 0.025],
            [-0.25, 0.10, 0.16],
            [0.0, 0.0, 0.16],
            [0.0, 0.0, 0.03],
            [0.0, 0.0, 0.03],
            [0.0, 0.0, 0.15],
        ]
    )
    knots = np.array([0.0, 0.12, 0.2, 0.32, 0.58, 0.78, 0.86, 1.0])
    p = np.repeat(way[:1], t.size, 0).astype(float)
    for k in range(1, len(knots)):
        s = _minjerk((u - knots[k - 1]) / (knots[k] - knots[k - 1]))
        p += s[:, None] * (way[k] - way[k - 1])
    # orientation: pointing down (R ~ diag(1,-1,-1)), yaw turned during the carry, slow wobble
    yaw = 0.35 * (1 - _minjerk((u - 0.32) / 0.26)) + 0.03 * np.sin(2 * np.pi * 0.7 * t + phase)
    tilt_x = np.radians(4) * np.sin(2 * np.pi * 0.31 * t + phase)
    tilt_y = np.radians(3) * np.sin(2 * np.pi * 0.23 * t + 1.0 + phase)
    R = np.diag([1.0, -1.0, -1.0]) @ rot_z(yaw) @ rot_x(tilt_x) @ rot_y(tilt_y)
    d = 0.07 - 0.02 * _minjerk((u - 0.12) / 0.06) + 0.02 * _minjerk((u - 0.80) / 0.05)
    return se3_from_Rp(R, p), d


def finger_points(d: np.ndarray, offset: float, z: float = -0.01) -> np.ndarray:
    """(N, 2, 3) finger-tip markers in {G}: on the x axis, |F1 - F2| = d + offset."""
    h = 0.5 * (d + offset)
    z0 = np.zeros_like(h)
    return np.stack([np.stack([h, z0, z0 + z], -1), np.stack([-h, z0, z0 + z], -1)], 1)


def dropout_mask(rng: np.random.Generator, shape, rate: float, burst: float = 1.0) -> np.ndarray:
    """(N, M) True = not seen. ``burst`` = mean run length in frames (1: independent)."""
    N, M = shape
    if burst <= 1.0:
        return rng.random((N, M)) < rate
    # two-state Markov chain with stationary probability ``rate`` and mean run length ``burst``
    p_end = 1.0 / burst
    p_start = rate * p_end / max(1 - rate, 1e-9)
    out = np.zeros((N, M), bool)
    state = rng.random(M) < rate
    u = rng.random((N, M))
    for i in range(N):  # generator only (tests), not a hot path
        state = np.where(state, u[i] >= p_end, u[i] < p_start)
        out[i] = state
    return out


def make_recording(
    markers,
    rng: np.random.Generator,
    *,
    duration: float = 25.0,
    rate: float = 120.0,
    noise: float = 2e-4,
    dropout: float = 0.1,
    burst: float = 1.0,
    trial: str = "trial_000",
    T_W_R: np.ndarray | None = None,
    phase: float = 0.0,
) -> MarkerRecording:
    """One trial of labelled markers in {W} with ground truth (``markers``: a MarkersConfig)."""
    t = np.arange(int(round(duration * rate)) + 1) / rate
    if T_W_R is None:
        T_W_R = se3_from_Rp(rot_z(0.3), [0.1, -0.05, 0.80])
    T_R_G, d = demo_motion(t, phase)
    T_W_G = T_W_R @ T_R_G
    Xg = markers.gripper_points()
    G = transform_points(T_W_G[:, None], Xg[None])
    Fg = transform_points(T_W_G[:, None], finger_points(d, markers.finger_marker_offset))
    Rm = np.broadcast_to(transform_points(T_W_R, markers.receptacle_points()), (t.size, len(markers.receptacle), 3))
    Y = np.concatenate([G, Fg, Rm], 1)
    Y = Y + noise * rng.standard_normal(Y.shape)
    Y[dropout_mask(rng, Y.shape[:2], dropout, burst)] = np.nan
    labels = [*markers.gripper, *markers.fingers, *markers.receptacle]
    truth = {"t": t, "T_W_G": T_W_G, "T_W_R": T_W_R, "T_R_G": T_R_G, "d_G": d}
    return MarkerRecording(
        trial=trial, t=t, labels=labels, markers=Y, source="", units_note="synthetic (m)", truth=truth
    )


__all__ = ["demo_motion", "make_recording", "dropout_mask", "finger_points"]
