defaults:
  - paper_em_gmr
  - paper_k16_gmr
