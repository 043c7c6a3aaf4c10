# GMM over xi = [t, p, r, d] + GMR given t (the paper's regressor). See lfd/stats/regressors.py.
name: gmr
n_components: 16        # K (the paper: 16); choose with lfd.stats.gmr.bic_scan
reg_covar: 1.0e-5       # added to covariance diagonals in standardised units
n_init: 1               # EM restarts (k-means inits only; not used when select is on)
init: time              # time | kmeans | k-means++ | random_from_data (when select is off)
max_iter: 200
tol: 1.0e-3
em: numpy               # numpy (vectorised) | sklearn (GaussianMixture): the same EM
coarse: 4               # > 1: EM first on every coarse-th sample, then on all from there (1: off)
select: true            # choose the EM start by leave-one-demonstration-out held-out likelihood
select_inits: [time, k-means++]   # candidate starts (time once, each other init select_restarts times)
select_restarts: 1      # seeds per random init; at most 8 candidates in all
rate_hz: 100.0          # query rate of the reference
reference_rotation: karcher   # chart centre R_ref: karcher | first | identity
align: none             # none (time-indexed) | phase | dtw
dtw_max_points: 400
dtw_band: 0.25
figures: true
