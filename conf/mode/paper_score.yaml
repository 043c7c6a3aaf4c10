# @package _global_
# The paper's placement score: the task average of det(J J^T) (the project's: of sqrt(det(J J^T))).
base_optimiser:
  score: det
