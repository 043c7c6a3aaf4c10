"""The ripple of a regressor's mean against the demonstrations' time-wise mean (issue 27, item 0).

    python -m lfd.studies.ripple RUN_DIR [JSON ...]

RUN_DIR: a run that has its filter stage (e.g. ``lfd stages=[demos,filter,regressor] run_dir=RUN_DIR``).
Prints, for the time-wise mean and for ``regressor=gmr`` with its defaults and with each JSON object of
``GMRParams`` fields (e.g. ``'{"n_components": 16}'``), the reversals of p_x, p_y, p_z (> 0.5 mm) and
r_x, r_y, r_z (> 0.05 deg; chart coordinates) of the mean on a 100 Hz grid, and the RMSE of the mean
position against every demonstration (mm, the regressor stage's ``rmse_vs_demos.pos_mm``).
"""

from __future__ import annotations

import json
import sys

import numpy as np

from lfd.artefacts import ArtefactStore
from lfd.stats.dataset import build_demos
from lfd.stats.reference import timewise_mean
from lfd.stats.regressors import GMRParams, GMRRegressor
from lfd.stats.smoothness import reversals_per_column

THRESHOLDS = [5e-4] * 3 + [np.deg2rad(0.05)] * 3


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    if not argv:
        print(__doc__.strip().splitlines()[2], file=sys.stderr)
        return 2
    demos = build_demos(list(ArtefactStore(argv[0]).load("filter")["trajectories"]))
    t = np.arange(0, min(float(x[-1]) for x in demos.t), 0.01)
    p_bar, _, _, Y = timewise_mean(demos, t)
    from lfd.geometry import so3_log

    r_bar = so3_log(demos.R_ref.T @ timewise_mean(demos, t)[1])
    print("time-wise mean", reversals_per_column(np.concatenate([p_bar, r_bar], 1), THRESHOLDS))
    for kw in [{}] + [json.loads(a) for a in argv[1:]]:
        mean, _ = GMRRegressor(GMRParams(**kw)).fit(demos, seed=0).predict(t)
        rmse = 1e3 * np.sqrt(np.nanmean(np.sum((mean[None, :, :3] - Y[..., :3]) ** 2, -1)))
        print(f"gmr {kw or 'defaults'}", reversals_per_column(mean[:, :6], THRESHOLDS), f"rmse_vs_demos {rmse:.3f} mm")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
