# Chapter 10: every thesis-versus-code decision that can move a number, ablated on chapter 6's seeds. The
# baseline of every comparison is chapter 6's own trials of the cell (its run file under the same profile:
# read from the trial cache). 20 trials per ablation on the cells whose flag is at stake, 10 elsewhere (issue
# 21); the notebook says what the full profile leaves out to keep the cold reproduce under 45 minutes.
full:
  n_trials_flagged: 20          # trials per ablation on the flagged cells (a flag is at stake)
  n_trials_other: 10            # trials per ablation elsewhere
  master_seed: 1                # chapter 6's: trial i of every variant has chapter 6's seed i
  n_updates: 49
  n_initial: 8
  n_jobs: -1
  scheduler: ""
  # the cells outside the thesis's spread in the full run (Table 6-2 single-GP queries, Table 6-6 multi-GP
  # viapoint distance); the chapter recomputes the flags from the trials
  flagged_cells: [viapoint_computer single, viaplane_var_computer multi]
  flagged_ablations: [query_loop, search_original, search_previous_stop, search_open_box, sigma_points,
                      rating_noise, noise_level, objectiveless, plane_weight, lambda_a, plant]
  other_cells: [viapoint_computer multi, viaplane_computer single, viaplane_computer multi,
                viaplane_var_computer single]
  other_ablations: [search_original]   # the decision the last round showed to move chapter 6 most
  tol_factor: 2.0               # the lambda_a ablation: twice each experiment's threshold
  thesis_exploration_std: 10.0  # the exploration ablation: Table 6-1's variance 100 read as such
quick:
  n_trials_flagged: 2
  n_trials_other: 2
tiny:
  n_trials_flagged: 1
  n_trials_other: 1
  flagged_cells: [viapoint_computer single]
  flagged_ablations: [query_loop, search_original]
  other_cells: []
  other_ablations: []
