"""Demonstration statistics: the trials' poses -> the reference the robot follows (issue 5).

    dataset.py     xi = [t, p, r, d] in {R}, r = log(R_ref^T R) unwrapped, valid samples only
    align.py       time alignment: none (time-indexed, default) | phase | dtw
    gmr.py         Mixture, vectorised GMR (Conditioner / condition), GaussianMixtureRegression on
                   plain arrays, sklearn EM on standardised data, bic_scan
    promp.py       ProMP on plain arrays
    regressors.py  the registered regressors gmr | baseline | promp (kind "regressor")
    wrench.py      wrench on {R}: anti-aliased resampling, time-wise mean and covariance
    reference.py   regress(): dataset -> fit -> Reference (+ metrics); choose_k() by BIC
    figures.py     the paper-style figures (the stage itself, and its artefacts: lfd/stages/regressor.py)
    synthetic.py   PoseTrajectory lists for tests and benchmarks
"""
