# @package _global_
# The paper's number of Gaussians, K = 16 at every size (the project: K = 32, scale=paper keeps 16); gmr's,
# in mode/regressor/paper_k16_gmr.yaml.
