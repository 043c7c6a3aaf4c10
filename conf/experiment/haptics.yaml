# @package _global_
# The haptic signatures over three seeds (each its own demonstrations, robot and noise): the tau_z
# twist, the landing F_z and the side M_x tells, each a per-trial statistic; lfd-aggregate pools the
# trials of the seeds and bootstraps every CI over them (aggregate_outcomes.md):
#   lfd -m +experiment=haptics             lfd-aggregate multirun/<date>/<time>
# With and without the demonstrator's twist: add demos.twist=true,false to the sweep.
hydra:
  sweeper:
    params:
      seed: 0,1,2
