# @package _global_
# The paper's base search: the grid only, no CMA-ES refinement from its best point.
base_optimiser:
  refine: none
