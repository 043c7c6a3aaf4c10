# @package _global_
# Recalibration on/off over 10 simulated robots, paired trial by trial: each robot_error.seed draws
# its joint offsets, base error, link-length errors (elastic joints and encoder noise as configured);
# both calibration arms of a seed face that robot, and every job runs the same displaced trials
# (one run seed), so a trial is a pair of outcomes: 20 jobs.
#   lfd -m hydra/launcher=parallel +experiment=calibration
#   lfd-aggregate multirun/<date>/<time> --paired calibration     (exact McNemar, Wilson CIs)
# Cheaper, from one finished run's placement (no demos, filter, regressor or placement per job):
#   python -m lfd.studies.robots_study RUN_DIR 10 12
replay:
  n_trials: 12
hydra:
  sweeper:
    params:
      calibration: none,joint_offsets
      robot_error.seed: 0,1,2,3,4,5,6,7,8,9
