n_trials: 2
duration: 10.0
render: false
plot: false
