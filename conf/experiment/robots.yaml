# @package _global_
# The default task on each built-in robot (docs/robots.md): the Kinova Gen3, the Franka Panda and the
# UR5e, each with its own nominal gains, without adaptation and with the wrench servo (the best policy
# on the box, docs/adaptation.md), on development robots (robot_error.seed 0, 1):
# 3 robots x 2 policies x 2 robots drawn = 12 jobs, then one aggregate table.
#   lfd -m +experiment=robots          (docs/robots.md: the table, its seeds and size)
#   lfd-aggregate multirun/<date>/<time> --metrics placement.best.x placement.best.y placement.best.yaw \
#     placement.best_score placement.tracking_err_mm_max replay.success_rate replay.ci95 \
#     replay.haptic_mismatch.torque_rmse_Nm.z replay.insertion.interventions.estimate
hydra:
  sweeper:
    params:
      robot: gen3,panda,ur5e
      adaptation: none,wrench_servo
      robot_error.seed: 0,1
