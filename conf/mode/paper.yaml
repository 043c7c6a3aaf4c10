# @package _global_
# Every formula as the paper has it (docs/concepts.md, "Paper mode and project mode"):
#   lfd mode=paper         (+experiment=paper: this and the paper's sizes)
# gmr's and se3_dls's values: mode/regressor/paper_gmr.yaml, mode/filter/paper_se3_dls.yaml.
defaults:
  - paper_law_stiff
  - paper_score
  - paper_grid
