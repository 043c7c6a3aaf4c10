"""Zero-phase low-pass smoothing of a pose trajectory on SO(3) x R^3.

Position: a zero-phase low-pass with the magnitude of a Butterworth filter of ``order``
(1 = the first-order filter of the paper) at ``cutoff_hz`` run forward and backward, i.e. gain
1 / (1 + (f/fc)^(2 order)): no lag, amplitude 1/2 (-6 dB) at ``cutoff_hz``. Applied by FFT
(numpy only; ``scipy.signal`` costs a second to import).

Rotation, on the group: (1) quaternions made sign-continuous are filtered the same way and
normalised, giving a smooth reference R_ref(t); (2) the residual rotation vectors
log(R_ref^T R) are filtered in that moving tangent space and mapped back,
R_s = R_ref exp(lowpass(log(R_ref^T R))). Step (2) removes what the chordal step (1) gets wrong to
first order, so the result equals filtering on the group up to terms of second order in the
(small) residuals. Runs per contiguous segment; segments too short for the filter's edge padding
are left as they are. Vectorised over samples.
"""

from __future__ import annotations

import numpy as np

from lfd.geometry import matrix_to_quat, quat_to_matrix, so3_exp, so3_log


def _pad_len(n: int, fs: float, cutoff_hz: float) -> int:
    return int(min(n - 1, np.ceil(3.0 * fs / cutoff_hz)))


def lowpass(x: np.ndarray, fs: float, cutoff_hz: float, order: int = 1) -> np.ndarray:
    """Zero-phase low-pass along axis 0 with gain 1 / (1 + (f / cutoff_hz)^(2 order)).

    That is the magnitude of a Butterworth filter of ``order`` run forward and backward (what
    ``scipy.signal.sosfiltfilt`` does, without its bilinear warping), applied by FFT: the line
    through the end samples is kept as it is, the remainder odd-reflected over ``3 fs / cutoff_hz``
    samples at both ends and mirrored, so the ends neither ring nor sag. Unchanged if < 4 samples.
    """
    x = np.asarray(x, float)
    n = x.shape[0]
    if n < 4:
        return x
    # a symmetric kernel with unit gain keeps straight lines: take out the line through the end
    # samples, filter the rest, put the line back. The rest is odd-reflected at both ends (value and
    # slope continue) and then mirrored, so its periodic extension (the FFT's) has no jump.
    shape = (-1,) + (1,) * (x.ndim - 1)
    s = np.linspace(0.0, 1.0, n).reshape(shape)
    line = x[:1] + s * (x[-1:] - x[:1])
    r = x - line
    k = _pad_len(n, fs, cutoff_hz)
    rp = np.concatenate([-r[k:0:-1], r, -r[-2 : -k - 2 : -1]], axis=0)
    rp = np.concatenate([rp, rp[::-1]], axis=0)
    L = rp.shape[0]
    f = np.fft.rfftfreq(L, d=1.0 / fs)
    H = 1.0 / (1.0 + (f / cutoff_hz) ** (2 * order))
    y = np.fft.irfft(np.fft.rfft(rp, axis=0) * H.reshape(shape), n=L, axis=0)
    return y[k : k + n] + line


def continuous_quat(R: np.ndarray) -> np.ndarray:
    """(N, 3, 3) -> (N, 4) wxyz with signs chosen so that consecutive quaternions agree (q.q' >= 0)."""
    q = matrix_to_quat(R, "wxyz", canonical=False)
    if len(q) > 1:
        flip = np.sum(q[1:] * q[:-1], -1) < 0
        sign = np.concatenate([[1.0], np.where(np.cumsum(flip) % 2 == 1, -1.0, 1.0)])
        q = q * sign[:, None]
    return q


def smooth_segment(t: np.ndarray, T: np.ndarray, cutoff_hz: float, order: int = 1) -> np.ndarray:
    """Smooth one contiguous, uniformly sampled segment of poses (N, 4, 4)."""
    if len(t) < 2:
        return T
    fs = (len(t) - 1) / (t[-1] - t[0])
    out = np.array(T, float, copy=True)
    out[:, :3, 3] = lowpass(T[:, :3, 3], fs, cutoff_hz, order)
    R = T[:, :3, :3]
    q = lowpass(continuous_quat(R), fs, cutoff_hz, order)
    R_ref = quat_to_matrix(q, "wxyz")
    r = so3_log(np.swapaxes(R_ref, -1, -2) @ R)
    out[:, :3, :3] = R_ref @ so3_exp(lowpass(r, fs, cutoff_hz, order))
    return out


def smooth_poses(
    t: np.ndarray, T: np.ndarray, segments: list[tuple[int, int]], cutoff_hz: float, order: int = 1
) -> np.ndarray:
    out = np.array(T, float, copy=True)
    for a, b in segments:
        out[a:b] = smooth_segment(t[a:b], T[a:b], cutoff_hz, order)
    return out


def smooth_scalar(t: np.ndarray, x: np.ndarray, segments, cutoff_hz: float, order: int = 1) -> np.ndarray:
    out = np.array(x, float, copy=True)
    for a, b in segments:
        if b - a >= 2:
            fs = (b - a - 1) / (t[b - 1] - t[a])
            out[a:b] = lowpass(x[a:b], fs, cutoff_hz, order)
    return out
