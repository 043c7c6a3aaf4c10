# @package _global_
# The paper's law with the gains it needs to lag the reference by less than the 1 mm feasibility
# limit: 10x the stiffness, so 10x shorter Euler steps (k_l dt and k_r dt as at the default gains).
defaults:
  - paper_law
solver:
  k_l: 4000.0
  k_r: 1000.0
  max_dt: 0.00025
  converge_dt: 0.00025
