# Chapter 2 / Section 6-2: PI^BB on the hand-coded return (the thesis's "PI^BB RL" baseline).
full:
  master_seed: 1        # trial i runs with sarl_lib.seeding.trial_seed(master_seed, i)
  n_trials: 20          # runs per task (thesis Tables 6-2 and 6-4: twenty attempts)
  n_updates: 49         # policy updates per run (facts 4.4)
  n_jobs: -1            # worker processes (-1: all cores)
  scheduler: ""         # dask scheduler address, e.g. "tcp://host:8786"; "" = local joblib workers
  w_point: 1.0          # weight of the squared viapoint distance
  w_plane: 3.0          # weight of the viaplane SSE: the original's static advanced baseline used 3 (facts 2.4)
