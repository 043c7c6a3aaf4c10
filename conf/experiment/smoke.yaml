# @package _global_
# The size preset scale=smoke as an experiment (kept for the short form):
#   lfd +experiment=smoke            lfd -m +experiment=smoke calibration=none,joint_offsets
defaults:
  - override /scale: smoke
