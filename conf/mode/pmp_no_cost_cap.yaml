# @package _global_
# The project's PMP law without the cost term's speed cap (the sum scaled uniformly at a limit).
defaults:
  - pmp
solver:
  cost_limit: false
