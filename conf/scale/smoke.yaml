# @package _global_
# The whole pipeline in miniature (a few seconds a stage): 2 short demonstrations, a 3 x 3 grid of
# bases without refinement, 2 replay trials, no filter, regressor and placement figures (and, as by default, no compilation).
#   lfd scale=smoke            lfd -m +experiment=regressors scale=smoke
# What belongs to one implementation is in scale/<group>/smoke_<implementation>.yaml and applies
# only while that implementation is chosen, so every other implementation composes with it.
regressor:
  figures: false
filter:
  figures: false
base_optimiser:
  figures: false
replay:
  n_trials: 2
  workers: 1
