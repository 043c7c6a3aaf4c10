# @package _global_
# The paper's formulas against the project's, whole and one difference at a time, at the smoke size
# with 10 replay trials (docs/concepts.md, "Paper mode and project mode"):
#   lfd -m +experiment=paper_vs_project
#   lfd-aggregate multirun/<date>/<time>
# A mode that finds no feasible base (the first-order law lags the reference) fails at calibration.
defaults:
  - override /scale: smoke
replay:
  n_trials: 10
hydra:
  sweeper:
    params:
      mode: project,paper,paper_score,pmp,pmp_no_feedforward,pmp_no_projection,pmp_no_cost_cap,paper_law,paper_law_stiff,paper_em,paper_filter
