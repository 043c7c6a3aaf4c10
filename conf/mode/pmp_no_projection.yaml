# @package _global_
# The project's PMP law with the cost term not projected into the null space of J.
defaults:
  - pmp
solver:
  project_cost: false
