"""What a perfect imitation would score on the haptic mismatch: each demonstration against the others.

A replay's phase-aligned mismatch (:func:`lfd.analysis.insertion.dtw_rmse`: the trial's wrench warped
onto the demonstrations' mean, RMSE per axis) cannot go to zero: the demonstrations differ from one
another. This scores each demonstration by the same metric against the mean of the *other* ones
(leave one out: against a mean it is part of, it would partly be compared with itself), its wrench
resampled onto the reference clock as the regressor's statistics are (``lfd.stats.wrench``).

    python -m lfd.studies.haptic_floor RUN_DIR      # a run past its regressor stage
"""

from __future__ import annotations

import argparse
import sys

import numpy as np

from lfd import api
from lfd.analysis.insertion import dtw_rmse
from lfd.errors import InputError, LfdError
from lfd.stats.wrench import resample_wrench, timewise_stats


def leave_one_out_rmse(t: np.ndarray, W: np.ndarray) -> np.ndarray:
    """(n, 6) each demonstration's DTW RMSE per axis against the mean of the others; ``W`` (n, T, 6) on
    ``t``, NaN where a demonstration has no wrench (its row is NaN then)."""
    W = np.asarray(W, float)
    n = len(W)
    if n < 2:
        raise ValueError(f"leave-one-out needs at least 2 demonstrations with a wrench, got {n}")
    out = np.full((n, 6), np.nan)
    for i in range(n):
        others, _ = timewise_stats(np.delete(W, i, axis=0))
        ok = np.all(np.isfinite(W[i]), axis=1)
        if ok.sum() >= 2:
            out[i] = dtw_rmse(t, others, t[ok], W[i][ok][None])[0]
    return out


def run_floor(run_dir: str) -> tuple[np.ndarray, list[str]]:
    """(rows, trial names) of :func:`leave_one_out_rmse` for a run's demonstrations (those with a wrench)."""
    run = api.load_run(run_dir)
    try:
        trajectories = run.artefacts["filter"]["trajectories"]
        ref = run.artefacts["regressor"]["reference"]
    except KeyError as e:
        raise InputError(
            f"{run_dir}: no {e.args[0]} stage in this run; expected a run past its regressor stage"
        ) from None
    has = [k for k, x in enumerate(trajectories) if x.wrench is not None and len(x.wrench) >= 2]
    if len(has) < 2:
        raise InputError(f"{run_dir}: {len(has)} demonstration(s) with a wrench; the floor needs at least 2")
    t = np.asarray(ref.t, float)
    window = float(np.median(np.diff(t)))  # the regressor's: the query spacing
    W = resample_wrench([trajectories[k].wrench_t for k in has], [trajectories[k].wrench for k in has], t, window)
    return leave_one_out_rmse(t, W), [str(getattr(trajectories[k], "trial", k)) for k in has]


def norms(R: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Each demonstration's force and torque mismatch (the norm over the axes, as a replay trial's is)."""
    return np.linalg.norm(R[:, :3], axis=1), np.linalg.norm(R[:, 3:], axis=1)


def floor_means(run_dir: str) -> dict:
    """The demonstrations' floor as one replay trial is scored: ``{"force_N", "torque_Nm"}``, the means over the
    demonstrations of :func:`norms` (``lfd-eval`` puts it beside every trial of the set)."""
    F, M = norms(run_floor(run_dir)[0])
    return {"force_N": float(np.nanmean(F)), "torque_Nm": float(np.nanmean(M))}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m lfd.studies.haptic_floor", description=__doc__.split("\n")[0])
    ap.add_argument("run_dir")
    a = ap.parse_args(argv)
    try:
        R, trials = run_floor(a.run_dir)
    except LfdError as e:
        print(e, file=sys.stderr)
        return 2
    F, M = norms(R)
    for k, r, f, m in zip(trials, R, F, M):
        print(
            f"demonstration {k}: force {' / '.join(f'{v:.3f}' for v in r[:3])} N (norm {f:.3f}), "
            f"torque {' / '.join(f'{v:.4f}' for v in r[3:])} N*m (norm {m:.4f})"
        )
    print(
        f"leave-one-out DTW RMSE over {len(R)} demonstrations: force {np.nanmin(F):.3f}-{np.nanmax(F):.3f} N "
        f"(mean {np.nanmean(F):.3f}), torque {np.nanmin(M):.4f}-{np.nanmax(M):.4f} N*m (mean {np.nanmean(M):.4f})"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
