# @package _global_
# The paper's experiment, made explicit: 4 demonstrations, GMM with K = 16, PMP with the
# manipulability cost on a 10 x 10 grid of bases over [-1, 1] m, joint impedance replay of 30 trials
# with the box displaced.   lfd +experiment=paper       (at the smoke size: lfd +experiment=paper scale=smoke)
# It fixes every stage's implementation and the paper's formulas (mode=paper: the score averages
# det(J J^T), the first-order PMP law without feedforward, null-space projection or cost cap, the
# grid without refinement, one k-means EM start, a first-order pose filter; docs/concepts.md);
# the command line still wins (+experiment=paper regressor=promp).
defaults:
  - override /demos: synthetic
  - override /filter: se3_dls
  - override /regressor: gmr
  - override /cost: manipulability
  - override /solver: pmp
  - override /base_optimiser: grid
  - override /calibration: joint_offsets
  - override /controller: joint_impedance
  - override /scale: paper
  - override /mode: paper
