# @package _global_
# The paper's law at the project's gains: q_dot = A (J^T K (x_G - x) - k_h grad h), h = -w det(J J^T),
# no feedforward, no null-space projection, no cost cap.
defaults:
  - pmp
solver:
  feedforward: false
  project_cost: false
  cost_limit: false
