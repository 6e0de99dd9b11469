# Section 6-3-1 / Table 6-2, Figs. 6-3 ... 6-7: viapoint task, computer expert, single GP and multi GP.
# Original protocols viapoint_single.m and viapoint_multi.m (facts 0); PI^BB baseline: chapter 2's runs.
full:
  experiment: viapoint_computer
  expert: computer          # the hand-coded return plus rating noise (thesis 6-1-1)
  protocol_single: viapoint_single
  protocol_multi: viapoint_multi
  n_trials: 20              # "twenty attempts" (thesis 6-3-1)
  master_seed: 1            # trial i: seeding.trial_seed(1, i); trial 0 is the run of chapter 5
  n_updates: 49             # facts 4.4
  n_initial: 8              # facts 5.2, single and multi
  n_jobs: -1
  scheduler: ""
  w_point: 1.0              # task weights of the expert (the viapoint task has one term)
  w_plane: 1.0
  tol_single: 0.1           # lambda_a, facts 0
  tol_multi: 0.1
  sigma_single: 0.004       # facts 0
  sigma_multi: 0.004
  noise_single: uniform     # VPSingleSegmentExpert: sigma * U(0, 1) (facts 2.3, 9.2 item 5)
  noise_multi: gaussian     # VPMultiSegmentExpert: sigma * N(0, 1), viapoint segment only
  use_sessions: false       # computer expert: no rating sessions
  baseline_w_point: 1.0     # chapter 2: w_point
  baseline_master_seed: 1   # the PI^BB baseline of chapter 2 (same parameters: its cached trials)
  baseline_n_trials: 20
  baseline_w_plane: 3.0
