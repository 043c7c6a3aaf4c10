"""Demonstration statistics: the trials' poses -> the reference the robot follows (issue 5).

    dataset.py     xi = [t, p, r, d] in {R}, r = log(R_ref^T R) unwrapped, valid samples only
    align.py       time alignment: none (time-indexed, default) | phase | dtw
    gmr.py         Mixture, vectorised GMR (Conditioner / condition), GaussianMixtureRegression on
                   plain arrays, EM on standardised data, bic_scan, leave_one_out (EM start choice)
    em.py          vectorised NumPy EM for full-covariance mixtures (scikit-learn's algorithm)
    promp.py       ProMP on plain arrays
    regressors.py  the registered regressors gmr | baseline | promp (kind "regressor")
    wrench.py      wrench on {R}: anti-aliased resampling, time-wise mean and covariance
    reference.py   regress(): dataset -> fit -> Reference (+ metrics); choose_k() by BIC
    figures.py     the paper-style figures;  stage.py  run_regressor (artefacts documented there)
    synthetic.py   PoseTrajectory lists for tests and benchmarks
"""
