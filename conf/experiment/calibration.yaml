# @package _global_
# Recalibration on/off at 0.5 deg joint offsets, over 5 simulated robots (each draws its own joint
# offsets and base error) and with/without the box displacement: 20 jobs.
#   lfd -m hydra/launcher=parallel +experiment=calibration
#   lfd-aggregate multirun/<date>/<time> --plot replay.success_rate
# One robot can be lucky (its errors absorbed by the lead-in and the joint compliance): compare
# methods over several robot draws, as here.
replay:
  n_trials: 12
robot_error:
  joint_offset_sigma_deg: 0.5
hydra:
  sweeper:
    params:
      calibration: none,joint_offsets
      robot_error.seed: 0,1,2,3,4
      replay.displacement.scale: 0,1
