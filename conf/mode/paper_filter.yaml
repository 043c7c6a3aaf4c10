# @package _global_
# The paper's pose smoothing: a first-order low-pass (the project: second order at the same cutoff);
# the value is se3_dls's, in mode/filter/paper_filter_se3_dls.yaml.
