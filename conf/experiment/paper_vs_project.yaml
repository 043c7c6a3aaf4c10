# @package _global_
# The paper's formulas against the project's, whole and one difference at a time, the whole pipeline at
# the smoke size with 10 replay trials (docs/concepts.md, "Paper mode and project mode"):
#   lfd -m +experiment=paper_vs_project
#   lfd-aggregate multirun/<date>/<time>
# The solver's laws one addition at a time: +experiment=pmp_laws (the placement only: some find no base).
defaults:
  - override /scale: smoke
replay:
  n_trials: 10
hydra:
  sweeper:
    params:
      mode: project,paper_score,pmp,paper_em,paper_k16,paper_filter,paper
