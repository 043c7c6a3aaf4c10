"""Marker-level fault handling before the pose filter: ghosts/outliers and swapped labels.

A frame whose closed-form fit leaves some marker further than ``threshold`` from the model is
re-examined with every candidate explanation at once (batched Kabsch over frames x candidates):

1. two labels swapped (every pair of markers): keeps all markers, so tried first; accepted when
   every marker then fits within ``threshold`` -> labels fixed in place, the frame is counted;
2. one marker wrong (ghost / outlier / relabelled to something else): leave-one-out, the best
   fitting subset wins; with >= 5 markers also leave-two-out;
3. nothing fits -> every marker of the frame is rejected (the frame becomes a gap).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from itertools import combinations

import numpy as np

from lfd.mocap.fit import _weights, kabsch, solvable


@dataclass
class CleanReport:
    rejected: np.ndarray  # (N, M) bool: marker observation discarded as outlier/ghost
    swapped: np.ndarray  # (N,) bool: labels swapped back in this frame
    frame_rejected: np.ndarray  # (N,) bool: no consistent subset, all markers dropped
    swap_pairs: dict = field(default_factory=dict)  # "A<->B" -> frames fixed

    def summary(self) -> dict:
        return {
            "markers_rejected": int(self.rejected.sum()),
            "frames_swapped_fixed": int(self.swapped.sum()),
            "swap_pairs": {k: int(v) for k, v in self.swap_pairs.items()},
            "frames_outlier_rejected": int(self.frame_rejected.sum()),
        }


def _candidates(M: int, swaps: bool):
    """List of (kind, permutation (M,), keep mask (M,), label) in order of preference."""
    out = []
    ident = np.arange(M)
    if swaps:
        for a, b in combinations(range(M), 2):
            p = ident.copy()
            p[a], p[b] = b, a
            out.append(("swap", p, np.ones(M, bool), (a, b)))
    for a in range(M):
        keep = np.ones(M, bool)
        keep[a] = False
        out.append(("drop", ident, keep, (a,)))
    if M >= 5:
        for a, b in combinations(range(M), 2):
            keep = np.ones(M, bool)
            keep[[a, b]] = False
            out.append(("drop", ident, keep, (a, b)))
    return out


def _worst(res: np.ndarray, Y: np.ndarray) -> np.ndarray:
    """Largest residual over the seen markers (..., M) -> (...); -1 with none seen; inf where a seen
    marker's residual is not finite (an overflowed fit: never an inlier)."""
    seen = np.isfinite(Y).all(-1)
    r = np.where(seen, np.where(np.isfinite(res), res, np.inf), -1.0)
    return r.max(-1) if r.shape[-1] else np.full(r.shape[:-1], -1.0)


def clean_markers(X, Y, w=None, threshold: float = 0.002, fix_swaps: bool = True, names=None, min_width: float = 0.005):
    """Return (Y_clean, CleanReport, Fit). ``Y_clean`` has swaps undone and rejected markers NaN;
    the Fit is the closed-form (Kabsch) fit of ``Y_clean`` (reused by the filters)."""
    X = np.asarray(X, float)
    Y = np.array(Y, float, copy=True)
    N, M = Y.shape[:2]
    names = list(names) if names is not None else [str(i) for i in range(M)]
    rep = CleanReport(np.zeros((N, M), bool), np.zeros(N, bool), np.zeros(N, bool))
    f = kabsch(X, Y, w, min_width)
    worst = np.where(f.ok, _worst(f.residual, Y), -1.0)
    # a solvable frame without a finite fit (absurd coordinates overflowed it) is re-examined too
    overflow = ~f.ok & solvable(X, _weights(Y, w), min_width)
    bad = np.flatnonzero((f.ok & (worst > threshold)) | overflow)
    # frames with exactly 3 markers and a bad residual cannot be repaired by dropping: rejected
    if bad.size == 0:
        return Y, rep, f
    cands = _candidates(M, fix_swaps)
    C = len(cands)
    Yb = Y[bad]  # (B, M, 3)
    Yc = np.empty((bad.size, C, M, 3))
    for c, (_, perm, keep, _) in enumerate(cands):
        Yc[:, c] = np.where(keep[None, :, None], Yb[:, perm], np.nan)
    wb = None if w is None else np.broadcast_to(np.asarray(w, float), (N, M))[bad]
    wc = None if wb is None else np.repeat(wb[:, None], C, 1).reshape(-1, M)
    fc = kabsch(X, Yc.reshape(-1, M, 3), wc, min_width)
    res = fc.residual.reshape(bad.size, C, M)
    okc = fc.ok.reshape(bad.size, C)
    wr = _worst(res, Yc)
    rms = fc.residual_rms.reshape(bad.size, C)
    passes = okc & (wr <= threshold)
    # preference: fewest markers dropped, then lowest rms
    n_kept = np.array([k.sum() if kind == "drop" else M for kind, _, k, _ in cands])
    score = np.where(passes, -n_kept[None] * 1.0 + np.nan_to_num(rms, nan=1.0) * 1e-3 / max(threshold, 1e-12), np.inf)
    best = np.argmin(score, axis=1)
    found = np.isfinite(score[np.arange(bad.size), best])
    perms = np.stack([c[1] for c in cands])  # (C, M)
    keeps = np.stack([c[2] for c in cands])
    is_swap = np.array([c[0] == "swap" for c in cands])
    P, K = perms[best], keeps[best] & found[:, None]
    seen = np.isfinite(Yb).all(-1)
    Ynew = np.take_along_axis(Yb, P[..., None], axis=1)
    Y[bad] = np.where(K[..., None], Ynew, np.nan)
    rep.rejected[bad] = ~K & seen & ~(is_swap[best] & found)[:, None]
    rep.frame_rejected[bad] = ~found
    sw = found & is_swap[best]
    rep.swapped[bad] = sw
    for c in np.unique(best[sw]):
        a, b = cands[c][3]
        rep.swap_pairs[f"{names[a]}<->{names[b]}"] = int(np.sum(best[sw] == c))
    # the closed-form fit of the cleaned frames, merged into the first one
    fb = kabsch(X, Y[bad], None if wb is None else wb, min_width)
    f.T[bad], f.ok[bad], f.n_used[bad] = fb.T, fb.ok, fb.n_used
    f.residual[bad], f.residual_rms[bad] = fb.residual, fb.residual_rms
    return Y, rep, f
