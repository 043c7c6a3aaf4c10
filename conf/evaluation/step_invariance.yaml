# Step-size invariance of the simulation (issue 25, item 2): the headline's best configuration with the
# physics step halved (0.25 ms: replay.physics_substeps=4; the landing's refinement halves with it), paired
# trial by trial with the default 0.5 ms step. A check of the model, not of a method: the target is that the
# success rate moves by less than its interval and the DTW mismatch by less than 10 %. Measured on the
# development draws (`lfd-eval --table step_invariance --robots 2`, docs/evaluation.md).
description: >
  gmr, mocap-perceived start, wrench servo: the default physics step (0.5 ms) against half of it (0.25 ms).
robots: 10          # robot_error.seed: development 0-9, evaluation 1000-1009
demo_sets: 3        # demos.seed (= seed): development 0-2, evaluation 1000-1002
trials: 30          # replay.n_trials: each robot's own 30 displacements
overrides: [markers=box, replay.perception=mocap, adaptation=wrench_servo]
rows:
  - name: step_0.5ms
    demo_sets: 1      # the fit is the same in both rows: the pair differs in the step only
    overrides: []
  - name: step_0.25ms
    demo_sets: 1
    overrides: [replay.physics_substeps=4]
comparisons:
  - [step_0.25ms, step_0.5ms]
