"""Record a simulated trial the way a lab gets it: mocap markers and an F/T sensor on one clock.

Markers (at ``mocap_hz``): the true marker positions of the rigid layout, linearly interpolated from
the 1 kHz physics to the frame times, plus white noise (``marker_noise`` per axis), occlusion gaps
(``dropout_frac`` of the samples lost, in gaps of ``gap_frames``) and optionally one label swap.

F/T: the F/T sensor model the replay uses too (``lfd.world.ft_sensor``, section ``ft_sensor``):
the support reaction on the receptacle (its weight included) through the anti-aliasing filter,
sampled at ``rate_hz``, with a per-trial bias, drift, noise and quantisation; the lab tares it (the
mean of the first ``tare_s`` seconds). The recorded wrench is the wrench the box puts on {R}, in
{R}: -(output - tare).

Both clocks start at t = 0 (frame k at k / mocap_hz, analog sample j at j / rate_hz); the C3D
stores rate_hz / mocap_hz analog samples per frame, so that ratio must be whole (1 kHz with the
default 125 Hz mocap: 8).
"""

from __future__ import annotations

import numpy as np

from lfd.geometry import interp_se3, se3_inv, transform_points
from lfd.synth.params import SyntheticParams
from lfd.synth.simulate import TrialSim
from lfd.types import MarkerRecording
from lfd.world import ft_sensor as FT
from lfd.world.markers import FINGER_MARKER_HEIGHT, Layout


def true_markers(sim: TrialSim, layout: Layout, T_W_R: np.ndarray, open_width: float) -> np.ndarray:
    """(N, M, 3) marker positions in {W} at the physics rate, in ``layout.labels`` order."""
    n = len(sim.t)
    pg = transform_points(sim.T_W_G[:, None], layout.gripper_points[None])  # (N, Mg, 3)
    h = layout.finger_marker_offset / 2
    f1 = np.zeros((n, 3))
    f1[:, 0] = open_width / 2 - sim.finger_q[:, 0] + h
    f1[:, 2] = -FINGER_MARKER_HEIGHT
    f2 = f1.copy()
    f2[:, 0] = -(open_width / 2 - sim.finger_q[:, 1] + h)
    pf = transform_points(sim.T_W_G[:, None], np.stack([f1, f2], 1))  # (N, 2, 3)
    pr = np.broadcast_to(transform_points(T_W_R, layout.receptacle_points), (n, len(layout.receptacle), 3))
    parts = [pg, pf, pr]
    if layout.box:  # markers on the box move with it
        parts.append(transform_points(sim.T_W_B[:, None], layout.box_points[None]))
    return np.concatenate(parts, 1)


def occlusion_mask(
    rng: np.random.Generator, n_frames: int, columns: np.ndarray, n_markers: int, frac: float, gap: tuple[int, int]
) -> np.ndarray:
    """(n_frames, n_markers) bool, True = not seen: random gaps in ``columns`` until ``frac`` of them is lost."""
    mask = np.zeros((n_frames, n_markers), bool)
    if frac <= 0 or len(columns) == 0:
        return mask
    target = frac * n_frames * len(columns)
    lo, hi = gap
    hi = min(hi, n_frames - 1)
    lo = min(lo, hi)
    while mask[:, columns].sum() < target:
        c = columns[rng.integers(len(columns))]
        length = int(rng.integers(lo, hi + 1))
        s = int(rng.integers(0, n_frames - length + 1))
        mask[s : s + length, c] = True
    return mask


def analog_ratio(mocap_hz: float, sensor: FT.FTSensorConfig) -> int:
    """Analog samples per marker frame; ValueError if the rates give no whole number."""
    ratio = sensor.rate_hz / mocap_hz
    if abs(ratio - round(ratio)) > 1e-9 or round(ratio) < 1:
        raise ValueError(
            f"ft_sensor.rate_hz={sensor.rate_hz:g} is not a whole multiple of demos.mocap_hz={mocap_hz:g} "
            "(a C3D stores a whole number of analog samples per marker frame); e.g. mocap_hz 100, 125, "
            "200 or 250 with a 1 kHz sensor"
        )
    return int(round(ratio))


def record(
    sim: TrialSim,
    layout: Layout,
    params: SyntheticParams,
    T_W_R: np.ndarray,
    open_width: float,
    rng: np.random.Generator,
    trial: str,
    sensor: FT.FTSensorConfig | None = None,
) -> MarkerRecording:
    """The lab's view of one simulated trial (markers in {W}, wrench on {R}), with its ground truth."""
    p = params
    sensor = sensor or FT.FTSensorConfig()
    labels = layout.labels
    M = len(labels)
    n_frames = int(np.floor(p.duration * p.mocap_hz + 1e-9))
    t = np.arange(n_frames) / p.mocap_hz
    ratio = analog_ratio(p.mocap_hz, sensor)
    wt = np.arange(n_frames * ratio) / sensor.rate_hz

    # --- markers ------------------------------------------------------------------------------
    P = true_markers(sim, layout, T_W_R, open_width)  # (N, M, 3)
    flat = P.reshape(len(sim.t), -1)
    truth_markers = np.stack([np.interp(t, sim.t, flat[:, k]) for k in range(flat.shape[1])], 1).reshape(n_frames, M, 3)
    markers = truth_markers + p.marker_noise * rng.standard_normal(truth_markers.shape)
    occl = labels if p.occluded_markers is None else list(p.occluded_markers)
    cols = np.array([labels.index(n) for n in occl], int)
    mask = occlusion_mask(rng, n_frames, cols, M, p.dropout_frac, p.gap_frames)
    swap = np.zeros(0, int)
    if p.swap_label:
        a, b = (
            p.swap_markers
            if p.swap_markers is not None
            else tuple(rng.choice(list(layout.gripper), size=2, replace=False))
        )
        ia, ib = labels.index(a), labels.index(b)
        length = int(rng.integers(p.swap_frames[0], p.swap_frames[1] + 1))
        # during the motion (after the first rest, before the retreat ends)
        k_lo = int(sim.plan.end("rest") * p.mocap_hz)
        k_hi = max(k_lo + 1, int(sim.plan.end("retreat") * p.mocap_hz) - length)
        k0 = int(rng.integers(k_lo, k_hi))
        k1 = min(n_frames, k0 + length)
        markers[k0:k1, [ia, ib]] = markers[k0:k1, [ib, ia]]
        mask[k0:k1, [ia, ib]] = mask[k0:k1, [ib, ia]]
        swap = np.array([ia, ib, k0, k1])
    markers[mask] = np.nan

    # --- F/T ----------------------------------------------------------------------------------
    # the physics starts at rest at t = 0 (sim.t is the end of each step)
    t_phys = np.r_[0.0, sim.t]
    phys = np.vstack([sim.ft_rest, sim.ft_reading])
    raw, drawn = FT.sense(t_phys, phys, wt, sensor, rng)
    wrench, tare = FT.tare(wt, raw, sensor.tare_s)
    reading = np.stack([np.interp(wt, t_phys, phys[:, k]) for k in range(6)], 1)
    wrench_true = -(reading - sim.ft_rest)
    bias = drawn["bias"]

    # --- ground truth at the frame times --------------------------------------------------------
    T_W_G = interp_se3(t, sim.t, sim.T_W_G)
    T_W_B = interp_se3(t, sim.t, sim.T_W_B)
    T_R_W = se3_inv(T_W_R)
    seated = np.interp(t, sim.t, sim.seated.astype(float)) > 0.5
    truth = {
        "t": t,
        "T_W_G": T_W_G,
        "T_W_R": T_W_R.copy(),
        "T_R_G": T_R_W @ T_W_G,
        "d_G": np.interp(t, sim.t, sim.d_G),
        "T_W_B": T_W_B,
        "T_R_B": T_R_W @ T_W_B,
        "markers": truth_markers,
        "occluded": mask,
        "swap": swap,
        "seated": seated,
        "inserted": np.array(sim.inserted),
        "box_start_R": sim.box_start_R.copy(),
        "wrench_t": wt,
        "wrench": wrench_true,
        "ft_bias": bias,
        "ft_tare": tare,
        "phase_names": np.array(sim.plan.names),
        "phase_t0": sim.plan.t0.copy(),
        "phase_t1": sim.plan.t1.copy(),
        "hand_target": np.stack([np.interp(t, sim.t, sim.q_target[:, k]) for k in range(6)], 1),
        # the person: where they aimed (their visual error), the box at the landing, the first
        # contact, the felt landings they corrected, their reaction time
        "aim_R": sim.aim_R.copy(),
        "align_R": sim.align_R.copy(),
        "landing_t": np.array(sim.landing_t),
        "haptic_retries": np.array(sim.haptic_retries),
        "reaction_delay": np.array(sim.reaction_delay),
        # their perception errors [dx, dy, dz m, dyaw rad] in the box's frame: the box at rest as seen, in the
        # hand as felt
        "seen_box_error": sim.perception.seen.copy(),
        "felt_in_hand_error": sim.perception.felt.copy(),
    }
    return MarkerRecording(
        trial=trial, t=t, labels=list(labels), markers=markers, wrench_t=wt, wrench=wrench, truth=truth
    )
