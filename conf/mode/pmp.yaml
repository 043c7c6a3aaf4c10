# @package _global_
# The first-order PMP law with the project's additions (feedforward, null-space projection, cost cap).
solver:
  law: pmp
