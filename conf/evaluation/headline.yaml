# The headline rows of the pre-registered table (issue 25, item 4): the best configuration this release
# has (gmr; the box's start pose seen by the mocap, the plan moved to it; the wrench servo) beside the
# same without the servo, on the held-out draws (`lfd-eval --table headline --split evaluation`).
# Every row runs with box markers (the perceiving replay needs them: markers=box), so the rows share
# their demonstrations, filter, regression and placement per demonstration set.
description: >
  gmr with the box pose perceived by mocap at each trial's start (replay.perception=mocap), with and
  without the wrench servo, default displacement, box starting at task.box_start.
robots: 10          # robot_error.seed: development 0-9, evaluation 1000-1009
demo_sets: 3        # demos.seed (= seed): development 0-2, evaluation 1000-1002
trials: 30          # replay.n_trials: each robot's own 30 displacements
rows:
  - name: perceiving_none
    overrides: [markers=box, replay.perception=mocap, adaptation=none]
  - name: perceiving_wrench_servo
    overrides: [markers=box, replay.perception=mocap, adaptation=wrench_servo]
comparisons:
  - [perceiving_wrench_servo, perceiving_none]
