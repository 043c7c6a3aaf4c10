# Discrete dynamic movement primitives, the quaternion DMP for the rotation. See lfd/stats/dmp.py.
name: dmp
n_basis: 50             # Gaussian basis functions of the forcing term per dimension
width: null             # basis width in phase units t / tau (null: the centre spacing)
alpha_z: 25.0           # spring-damper gain, 1 per tau
beta_z: null            # null: alpha_z / 4 (critically damped)
x_end: 0.01             # canonical phase left at the end (alpha_x = -ln x_end)
scaling: none           # none | goal (forcing times goal - start, Ijspeert)
fit: trajectory         # trajectory (least squares on the samples) | forcing (Ijspeert's, from derivatives)
ridge: 1.0e-8           # on the weight fit, relative
hold: 0.2               # the fit holds each trial at its goal for hold * tau after its end
steps: 2500             # integration steps per tau
reg: 0.0                # added to the covariance diagonal, SI units of [p, r, d]
observation_noise: true # add the covariance of the trials' residuals about their rollouts
rate_hz: 100.0
reference_rotation: karcher
align: none
dtw_max_points: 400
dtw_band: 0.25
figures: true
