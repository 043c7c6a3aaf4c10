# Calibration against none with the power to decide it (issue 25: "clustered paired p < 0.01"), pre-registered
# on 2026-12-25 before it was run. Why 60 robots: the effect is a robot's, not a trial's. In the calibration
# table's first 6 held-out robots (conf/evaluation/calibration.yaml, interim) the uncalibrated robot seated
# every trial on 5 and none on robot 1003, whose offsets put the tool 9.1 mm RMS off (calibration's marker
# residual before it) and drove the wrench servo to its 15 mm limit. The sign-flip test over robots reaches
# p < 0.01 only with >= 8 robots that differ, all one way (p = 2 / 2^8); at 1 robot in 6 differing, 60
# robots have >= 8 with probability 0.80 (binomial; 0.93 at 1 in 5; 10 robots: 0.00002). Robots 1000-1009 are
# the calibration table's, the same jobs (their records can go into this table's --out/records/), 1010-1059 new.
description: >
  gmr, mocap-perceived start, wrench servo, one demonstration set: the recalibration against none over 60
  held-out robots, paired trial by trial (120 jobs, ~8 CPU-hours here).
robots: 60          # robot_error.seed: evaluation 1000-1059
demo_sets: 3        # the split's rule; both rows run one set, said explicitly
trials: 30
overrides: [markers=box, replay.perception=mocap, adaptation=wrench_servo]
rows:
  - name: calibrated
    demo_sets: 1
    overrides: []
  - name: calibration_none
    demo_sets: 1
    overrides: [calibration=none]
comparisons:
  - [calibrated, calibration_none]
