"""Demonstration statistics: the trials' poses -> the reference the robot follows.

dataset.py     xi = [t, p, r, d] in {R}, r = log(R_ref^T R) unwrapped, valid samples only
align.py       time alignment: none (time-indexed, default) | phase | dtw
coverage.py    how many trials observe each reference time; refusing times too few observe
checks.py      warnings about the demonstrations (grasps far apart, a gripper never closing, odd durations)
mixture.py     Mixture, vectorised GMR (Conditioner / condition)
gmr.py         GaussianMixtureRegression on plain arrays, EM on standardised data
gmr_selection.py  bic_scan (K by BIC), leave_one_out (EM start choice)
em.py          vectorised NumPy EM for full-covariance mixtures (scikit-learn's algorithm)
promp.py       ProMP on plain arrays
regressors.py  the regressors' contract (CommonParams, DemoRegressor); the registered gmr | baseline
primitive_regressors.py  the registered movement primitives promp | dmp (kind "regressor")
dmp.py         discrete DMP and the quaternion DMP on plain arrays
wrench.py      wrench on {R}: anti-aliased resampling, time-wise mean and covariance
tpgmm_model.py the TP-GMM on plain arrays (block-diagonal EM over the task frames, frame-wise GMR)
tpgmm_product.py  its reproduction: the frame-wise Gaussians moved into {R}, their product on SO(3)
tpgmm.py       the registered regressor tpgmm; regenerate() from the stored model for new frames
reference.py   regress(): dataset -> fit -> Reference (+ metrics); choose_k() by BIC
plots.py       the paper-style figures (the stage itself, and its artefacts: lfd/stages/regressor.py)
"""
