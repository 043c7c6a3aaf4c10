# Time-normalised mean and spread of the demonstrations. See lfd/stats/regressors.py.
name: baseline
reg: 0.0                # added to the covariance diagonal, SI units of [p, r, d]
rate_hz: 100.0
reference_rotation: karcher
align: none
dtw_max_points: 400
dtw_band: 0.25
figures: true
min_trials_observed: 2     # fewest trials that must see the gripper at a reference time (capped at the number of trials)
max_unobserved_s: 0.5      # longest stretch seen by fewer trials that is bridged (s); longer: refused, or cut at the end
