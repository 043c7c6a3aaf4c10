# GMM over xi = [t, p, r, d] + GMR given t (the paper's regressor). See lfd/stats/regressors.py.
name: gmr
n_components: 16        # K (the paper: 16); choose with lfd.stats.gmr.bic_scan
reg_covar: 1.0e-5       # added to covariance diagonals in standardised units
n_init: 1               # EM restarts (k-means inits only)
init: time              # time | kmeans | k-means++ | random_from_data
max_iter: 200
tol: 1.0e-3
rate_hz: 100.0          # query rate of the reference
reference_rotation: karcher   # chart centre R_ref: karcher | first | identity
align: none             # none (time-indexed) | phase | dtw
dtw_max_points: 400
dtw_band: 0.25
figures: true
min_trials_observed: 2     # fewest trials that must see the gripper at a reference time (capped at the number of trials)
max_unobserved_s: 0.5      # longest stretch seen by fewer trials that is bridged (s); longer: refused, or cut at the end
