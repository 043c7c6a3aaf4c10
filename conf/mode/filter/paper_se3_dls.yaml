defaults:
  - paper_filter_se3_dls
