# @package _global_
# The paper's GMM fit: one EM run from a k-means start on the full data (the project: the start chosen by
# held-out likelihood among time bins and k-means++, EM first on every 4th sample); the values are gmr's,
# in mode/regressor/paper_em_gmr.yaml.
