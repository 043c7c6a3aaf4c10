# @package _global_
# Online adaptation from the sensed wrench against none, paired trial by trial: every job runs the
# same displaced trials (one run seed), each robot_error.seed draws one simulated robot that every
# policy faces; at the default box displacement (sigma 3 mm / 5 deg) and at twice it (6 mm / 10 deg):
# 4 policies x 3 robots x 2 scales = 24 jobs.
#   lfd -m hydra/launcher=parallel +experiment=adaptation
#   lfd-aggregate multirun/<date>/<time> --paired adaptation --baseline none
# (McNemar of each policy against none per robot-pooled scale, the paired differences of peak force,
# filter interventions, DTW wrench RMSE and time to seat, one trial's wrench with and without each.)
# A policy of your own: plugins/<file>.py, then adaptation=none,<yours> on the command line.
hydra:
  sweeper:
    params:
      adaptation: none,rim_recovery,search,wrench_servo
      robot_error.seed: 0,1,2
      replay.displacement.scale: 1,2
