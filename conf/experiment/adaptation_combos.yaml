# @package _global_
# The adaptation stacked with each regressor and calibration method, at a small trial count: 4
# policies x 2 regressors x 2 calibrations x 3 robots = 48 jobs of 6 trials (default displacement).
# The pooled table has one row per policy, regressor and calibration; the paired one compares each
# policy with none within every regressor and calibration:
#   lfd -m hydra/launcher=parallel +experiment=adaptation_combos
#   lfd-aggregate multirun/<date>/<time> --paired adaptation --baseline none
# Markers on the box in every job: tpgmm's frame {B0} is observed by them (the demonstrations differ
# from the default run's, the same for both regressors).
defaults:
  - override /markers: box
replay:
  n_trials: 6
hydra:
  sweeper:
    params:
      adaptation: none,rim_recovery,search,wrench_servo
      regressor: gmr,tpgmm
      calibration: none,joint_offsets
      robot_error.seed: 0,1,2
