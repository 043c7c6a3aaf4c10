# Calibration and twice the displacement under the headline's best configuration (issue 25): the two
# numbers the headline table does not decide, pre-registered before either was run on the evaluation split
# (`lfd-eval --table calibration --split evaluation`). Every row perceives the box's start by mocap
# (markers=box, replay.perception=mocap) and runs the wrench servo, as the headline's best row does.
description: >
  gmr, mocap-perceived start, wrench servo: with and without the recalibration (one demonstration set,
  paired trial by trial per robot) and at twice the default displacement (three demonstration sets).
robots: 10          # robot_error.seed: development 0-9, evaluation 1000-1009
demo_sets: 3        # demos.seed (= seed): development 0-2, evaluation 1000-1002
trials: 30          # replay.n_trials: each robot's own 30 displacements
overrides: [markers=box, replay.perception=mocap, adaptation=wrench_servo]
rows:
  - name: calibrated
    demo_sets: 1
    description: >
      one demonstration set, said explicitly: the recalibration estimates the robot from the robot's own
      markers and joint readings, not from the fit, and the comparison is paired within the set (the fit's
      spread over three sets is in the headline table and in the x2 row)
    overrides: []
  - name: calibration_none
    demo_sets: 1
    description: the same jobs without the recalibration (nominal joint offsets and base pose)
    overrides: [calibration=none]
  - name: calibrated_x2
    description: twice the default displacement (target >= 80 % seated)
    overrides: [replay.displacement.scale=2]
comparisons:
  - [calibrated, calibration_none]
