# @package _global_
# What decides success, measured: every job displaces the box deterministically, one axis block at a
# time (x, then y, then yaw, then all three together), at 7 levels over +-6 mm / +-12 deg (28 trials);
# the jobs are seeds (demonstrations, robot, sensor noise), pooled by lfd-aggregate into
# aggregate_outcomes.md (success per level and axis, attribution, haptic signatures over all trials):
#   lfd -m +experiment=displacement        lfd-aggregate multirun/<date>/<time>
# Random displacements at one scale instead: replay.displacement.distribution=normal (pos_mm = sigma).
replay:
  n_trials: 28
  displacement:
    distribution: sweep
    levels: 7
    pos_mm: 6.0
    yaw_deg: 12.0
hydra:
  sweeper:
    params:
      seed: 0,1,2
