# The pre-registered evaluation table (issue 25, item 4): run by `lfd-eval` (docs/evaluation.md).
# Rows are configurations (overrides on top of the default run); the protocol sets every seed per job
# (robots, displacements, demonstration sets; a row may not), so the same file runs on the development
# draws (`lfd-eval`) and, unchanged, on the held-out evaluation draws (`lfd-eval --split evaluation`).
description: >
  Calibration, online adaptation and domain randomisation on the default run, each row over the same
  robots, their own fresh displacements and the same demonstration sets, paired trial by trial.
robots: 10          # robot_error.seed: development 0-9, evaluation 1000-1009
demo_sets: 3        # demos.seed (= seed): development 0-2, evaluation 1000-1002
trials: 30          # replay.n_trials: each robot's own 30 displacements
rows:
  - name: none
    overrides: [adaptation=none]
  - name: wrench_servo
    overrides: [adaptation=wrench_servo]
  - name: calibration_none
    overrides: [adaptation=none, calibration=none]
  - name: none_x2
    overrides: [adaptation=none, replay.displacement.scale=2]
  - name: wrench_servo_x2
    overrides: [adaptation=wrench_servo, replay.displacement.scale=2]
  - name: none_randomised
    description: friction and contact softness drawn per trial, relative sigma 0.3
    overrides: [adaptation=none, replay.randomise.friction_rel=0.3, replay.randomise.softness_rel=0.3]
  - name: wrench_servo_randomised
    overrides: [adaptation=wrench_servo, replay.randomise.friction_rel=0.3, replay.randomise.softness_rel=0.3]
comparisons:
  - [wrench_servo, none]
  - [none, calibration_none]
  - [wrench_servo_x2, none_x2]
  - [wrench_servo_randomised, none_randomised]
