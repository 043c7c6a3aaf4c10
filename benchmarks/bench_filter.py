"""Pose filter: speed and accuracy on 4 trials x 25 s at 120 Hz (sigma 0.2 mm, 10 % dropouts).

python -m benchmarks.run -k filter
"""

from __future__ import annotations

import time

import numpy as np


def _recordings(n=4, duration=25.0):
    from lfd.testing.mocap import make_recording
    from lfd.world.markers import MarkersConfig

    m = MarkersConfig()
    rng = np.random.default_rng(7)
    return m, [
        make_recording(m, rng, duration=duration, noise=2e-4, dropout=0.1, trial=f"d{i}", phase=i) for i in range(n)
    ]


def _best_of(fn, k=3):
    best = np.inf
    out = None
    for _ in range(k):
        t0 = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - t0)
    return best, out


def _run(filt, m, recs):
    return [filt.process(r, m)[1] for r in recs]


def _pooled(reps, key):
    n = np.array([r["frames_evaluated"] for r in reps])
    v = np.array([r[key] for r in reps])
    return float(np.sqrt(np.sum(n * v * v) / n.sum()))


def bench_filter() -> list[dict]:
    from lfd.mocap.filters import FilterParams, KabschFilter, Se3DlsFilter, Se3DlsParams

    m, recs = _recordings()
    dls, kab = Se3DlsFilter(Se3DlsParams()), KabschFilter(FilterParams())
    _run(dls, m, recs[:1])  # warm-up (imports, caches)
    t_dls, rep_dls = _best_of(lambda: _run(dls, m, recs))
    t_kab, rep_kab = _best_of(lambda: _run(kab, m, recs))
    rep_body = _run(KabschFilter(FilterParams(finger_midpoint="off")), m, recs)
    frames = sum(len(r.t) for r in recs)
    common = (
        f"4 trials x 25 s at 120 Hz ({frames} frames), 4 gripper + 2 "
        "finger + 4 receptacle markers, sigma 0.2 mm, 10% dropouts"
    )
    return [
        {
            "name": "filter: 4 trials x 25 s, whole chain (s)",
            "ours": t_dls,
            "peer": t_kab,
            "peer_name": "kabsch (same chain, closed form, no smoothing)",
            "unit": "s",
            "higher_is_better": False,
            "notes": f"se3_dls: clean + warm-started damped GN + gap fill + smoothing; best of 3; {common}",
        },
        {
            "name": "filter: position error RMS vs truth",
            "ours": _pooled(rep_dls, "pos_err_mm_rms"),
            "peer": _pooled(rep_kab, "pos_err_mm_rms"),
            "peer_name": "kabsch",
            "unit": "mm",
            "higher_is_better": False,
            "notes": f"target <= 0.3 mm; {common}",
        },
        {
            "name": "filter: rotation error RMS vs truth",
            "ours": _pooled(rep_dls, "rot_err_deg_rms"),
            "peer": _pooled(rep_kab, "rot_err_deg_rms"),
            "peer_name": "kabsch",
            "unit": "deg",
            "higher_is_better": False,
            "notes": f"target <= 0.3 deg; {common}",
        },
        {
            "name": "filter: position error RMS vs truth, baseline on body markers only",
            "ours": _pooled(rep_dls, "pos_err_mm_rms"),
            "peer": _pooled(rep_body, "pos_err_mm_rms"),
            "peer_name": "kabsch, finger_midpoint=off",
            "unit": "mm",
            "higher_is_better": False,
            "notes": f"rotation: ours {_pooled(rep_dls, 'rot_err_deg_rms'):.3f} deg, "
            f"peer {_pooled(rep_body, 'rot_err_deg_rms'):.3f} deg; {common}",
        },
    ]


def bench_kabsch_core() -> list[dict]:
    """Our batched weighted Kabsch against scipy's Rotation.align_vectors called per frame."""
    from scipy.spatial.transform import Rotation

    from lfd.mocap.fit import kabsch

    m, recs = _recordings(n=4)
    X = m.gripper_points()
    Y = np.concatenate([r.markers[:, :4] for r in recs])
    Y = Y[np.isfinite(Y).all(axis=(1, 2))]  # frames with all markers, so both solve the same problem
    t_ours, f = _best_of(lambda: kabsch(X, Y))

    def per_frame():
        out = np.empty((len(Y), 3, 3))
        cx = X.mean(0)
        for i in range(len(Y)):
            cy = Y[i].mean(0)
            out[i] = Rotation.align_vectors(Y[i] - cy, X - cx)[0].as_matrix()
        return out

    t_peer, Rs = _best_of(per_frame, k=1)
    err = float(np.abs(Rs - f.T[:, :3, :3]).max())
    return [
        {
            "name": f"kabsch core: {len(Y)} frames (ms)",
            "ours": t_ours * 1e3,
            "peer": t_peer * 1e3,
            "peer_name": "scipy Rotation.align_vectors per frame",
            "unit": "ms",
            "higher_is_better": False,
            "notes": f"same rotations to {err:.1e}",
        }
    ]


if __name__ == "__main__":
    import json

    print(json.dumps(bench_filter() + bench_kabsch_core(), indent=1))
