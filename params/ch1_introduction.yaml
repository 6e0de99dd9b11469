# Chapter 1: the two tasks (Figs. 1-2, 1-3) and the detour of a too-simple reward (Fig. 1-1).
full:
  master_seed: 1        # same as chapter 2: its first n_trials viapoint baseline trials are these runs
  n_trials: 5           # PI^BB runs drawn in Fig. 1-1
  n_updates: 49         # policy updates per run (facts 4.4)
  n_jobs: -1            # worker processes (-1: all cores)
