# @package _global_
# The paper's sizes, made explicit: 4 demonstrations, GMM with K = 16, a 10 x 10 grid of bases,
# 30 replay trials (the implementation-specific ones in scale/<group>/paper_<implementation>.yaml).
replay:
  n_trials: 30
