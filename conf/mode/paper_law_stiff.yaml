# @package _global_
# The paper's law with the gains it needs to lag the smoke size's reference (up to 0.35 m/s) by less than
# the 1 mm feasibility limit: 15x the stiffness, so 15x shorter Euler steps (k_l dt and k_r dt as at the
# default gains), and a cost gain whose term alone stays within the velocity limits (at k_h = 1 it asks
# for ~25 rad/s, and the whole q_dot, task term included, is scaled down with it). The 15x stiffer
# attractor converges on the first pose within its 1 s.
defaults:
  - paper_law
solver:
  k_l: 6000.0
  k_r: 1500.0
  k_h: 0.01
  max_dt: 0.00016666666666666666
  converge_dt: 0.00016666666666666666
  converge_s: 1.0
