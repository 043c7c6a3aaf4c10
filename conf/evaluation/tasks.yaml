# Both built-in tasks under the best configuration this release has (issue 29's bound: >= 90 % seated
# at a displacement of 1 mm / 2 deg, the part-hole penetration <= 0.05 mm): gmr, the part's start seen
# by the mocap and the plan moved to it (markers=box replay.perception=mocap), the wrench servo without
# its twist law (a round peg refuses it: adaptation.gain_twist=0), each task's own release (the peg's is
# felt: task.release, docs/tasks.md). The tasks table of docs/tasks.md on the held-out draws:
#   lfd-eval --table tasks --split evaluation --jobs 2
# The rows are two tasks, not two policies on the same trials: no paired comparison.
description: >
  box_in_box and peg_in_hole: gmr with the part's start perceived by mocap at each trial's start
  (replay.perception=mocap), the wrench servo without its twist law, displacement sigma 1 mm / 2 deg.
robots: 10          # robot_error.seed: development 0-9, evaluation 1000-1009
demo_sets: 3        # demos.seed (= seed): development 0-2, evaluation 1000-1002
trials: 30          # replay.n_trials: each robot's own 30 displacements
overrides:
  - regressor=gmr
  - markers=box
  - replay.perception=mocap
  - adaptation=wrench_servo
  - adaptation.gain_twist=0
  - replay.displacement.pos_mm=1
  - replay.displacement.yaw_deg=2
rows:
  - name: box_in_box
    overrides: [task=box_in_box]
  - name: peg_in_hole
    overrides: [task=peg_in_hole]
