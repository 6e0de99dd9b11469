# A first look in a few minutes: few trials, fewer policy updates. Applied to every run that has the key.
n_trials: 2
n_updates: 20
baseline_n_trials: 2
