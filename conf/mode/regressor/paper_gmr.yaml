defaults:
  - paper_em_gmr
