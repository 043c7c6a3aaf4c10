# @package _global_
# The paper's GMM fit: one EM run on the full data, from K equal-count time bins (the classical start of
# a time-driven GMR; the paper names none); the project: the start chosen by held-out likelihood among
# time bins and k-means++, EM first on every 4th sample. The values are gmr's, in
# mode/regressor/paper_em_gmr.yaml.
