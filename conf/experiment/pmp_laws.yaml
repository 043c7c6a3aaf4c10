# @package _global_
# The PMP law from the project's to the paper's, one addition at a time, the stages up to the placement
# at the smoke size (a law that lags the reference finds no feasible base, and a run without a base
# stops there; docs/concepts.md, "Paper mode and project mode"):
#   lfd -m +experiment=pmp_laws
defaults:
  - override /scale: smoke
stages: [demos, filter, regressor, placement]
hydra:
  sweeper:
    params:
      mode: project,pmp,pmp_no_feedforward,pmp_no_projection,pmp_no_cost_cap,paper_law,paper_law_stiff
