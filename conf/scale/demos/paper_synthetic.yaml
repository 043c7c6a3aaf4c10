n_trials: 4
