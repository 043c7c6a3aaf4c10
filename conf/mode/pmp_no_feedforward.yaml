# @package _global_
# The project's PMP law without the reference-twist feedforward J^+ V_ref.
defaults:
  - pmp
solver:
  feedforward: false
