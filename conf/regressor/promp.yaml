# Probabilistic movement primitive on the phase t / t_end. See lfd/stats/promp.py.
name: promp
n_basis: 30
width: null             # basis width in phase units (null: the centre spacing)
ridge: 1.0e-8
prior: 1.0e-10
observation_noise: true
rate_hz: 100.0
reference_rotation: karcher
align: none
dtw_max_points: 400
dtw_band: 0.25
figures: true
min_trials_observed: 2     # fewest trials that must see the gripper at a reference time (capped at the number of trials)
max_unobserved_s: 0.5      # longest stretch seen by fewer trials that is bridged (s); longer: refused, or cut at the end
