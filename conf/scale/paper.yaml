# @package _global_
# The paper's sizes: 4 demonstrations, GMM with K = 16, a 10 x 10 grid of bases, 30 replay trials.
# All but K are the models' defaults (a preset states only what differs, so it cannot drift from a
# changed model unnoticed; tests/foundation/test_ablations_compose.py checks the paper's sizes); the
# implementation-specific ones are in scale/<group>/paper_<implementation>.yaml.
{}
