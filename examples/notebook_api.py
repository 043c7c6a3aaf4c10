"""The Python API in one script (each block works as a notebook cell).

    python examples/notebook_api.py [RUN_DIR]

Runs the first three stages at the smoke size, reads the run back, then uses the building blocks
on plain arrays: a GMR of the demonstrated positions, the scores of a few bases, the PMP solution
from the best of them, and one MuJoCo replay trial of that solution.
"""

import sys
import tempfile
from pathlib import Path

import numpy as np

import lfd

run_dir = Path(sys.argv[1]) if len(sys.argv) > 1 else Path(tempfile.mkdtemp()) / "run"

# 1. a validated config, as `lfd +experiment=smoke stages=[...]` would run it
cfg = lfd.compose(["+experiment=smoke", "stages=[demos,filter,regressor]", "progress=false"])
print("regressor:", cfg.regressor.name, "K =", cfg.regressor.n_components, "| trials:", cfg.demos.n_trials)

# 2. run it (finished stages with the same config are reused on a second call)
summary = lfd.run(cfg, run_dir)
print("filter position error [mm]:", round(summary["filter"]["pos_err_mm_rms"], 3))

# 3. read it back: typed artefacts per stage and the summary
run = lfd.load_run(run_dir)
ref = run.artefacts["regressor"]["reference"]
trajectories = run.artefacts["filter"]["trajectories"]
print("stages:", run.stages, "| reference:", ref.p.shape, "samples over", round(float(ref.t[-1]), 2), "s")

# 4. building blocks on plain arrays: GMR of p(t) over every trial's valid samples
t = np.concatenate([tr.t[tr.valid] - tr.t[0] for tr in trajectories])
p = np.concatenate([tr.p_R_G[tr.valid] for tr in trajectories])
gmr = lfd.fit_gmr(t, p, n_components=16)
mean, cov = gmr.predict(t)  # (N, 3) and (N, 3, 3)
rms = np.sqrt(np.mean(np.sum((mean - p) ** 2, axis=1)))
print(
    "GMR of p(t): RMS vs the demonstrations [mm]:",
    round(float(rms * 1e3), 2),
    "| the stage's 8-D model:",
    round(summary["regressor"]["rmse_vs_demos"]["pos_mm"], 2),
)

# 5. score a few bases [x, y, yaw] in {R} in one batch, each facing the reference's centre
step = max(1, len(ref.t) // 200)  # every 5th sample keeps the example quick
short = lfd.reference(ref.t[::step], ref.p[::step], ref.R[::step], ref.d[::step])
centre = ref.p[:, :2].mean(0)
xy = np.array([[0.0, 0.6], [-0.6, 0.0], [0.0, 0.0]])
bases = np.column_stack([xy, np.arctan2(centre[1] - xy[:, 1], centre[0] - xy[:, 0])])
ev = lfd.place(short, bases)
print("placement scores:", [None if np.isnan(s) else round(float(s), 4) for s in ev.score], "reasons:", ev.reason)
best = bases[int(np.nanargmax(ev.score))]

# 6. the PMP solution from the best of them, at the reference's full rate, and one MuJoCo trial of it
sol = lfd.solve_pmp(ref, best)
print("PMP max tracking error [mm]:", round(float(sol.err_pos[0].max() * 1e3), 3))
# (the box put centred under the planned grasp: a scenario defined by the plan, docs/concepts.md; at
# task.part_start a blind robot following two smoke demonstrations may miss it)
trial = lfd.replay_trial(sol.t, sol.q[0], ref.d, best, replay={"held_nominal": "grasp"})
print("replay trial: success", trial.success, "| steps logged", len(trial.t))

# 7. plugins are selectable from Python after discover (the example plugin of plugins/)
lfd.discover([Path(__file__).resolve().parent.parent / "plugins"])
print("filters:", lfd.options("filter"))
ma = lfd.build("filter", "moving_average", window=9)
print("built:", type(ma).__name__, "window", ma.params.window)
