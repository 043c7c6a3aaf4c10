smoothing:
  order: 1
