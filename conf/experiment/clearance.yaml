# @package _global_
# Success against the receptacle clearance (per side, m), 5 levels; the demonstrations are regenerated
# for each clearance (they depend on the scene). lfd-aggregate pools the rate per clearance (Wilson 95%)
# and writes the outcome statistics of each (aggregate_outcomes.md):
#   lfd -m +experiment=clearance           lfd-aggregate multirun/<date>/<time>
hydra:
  sweeper:
    params:
      task.clearance: 0.00025,0.0005,0.001,0.0015,0.002
