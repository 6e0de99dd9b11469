# Section 6-5-1 / Table 6-6, Figs. 6-23 ... 6-26: viapoint + viaplane, variance features, computer expert.
# Original protocols viapoint_advancedx_var_single.m and viapoint_advancedx_var_multi.m (facts 0).
full:
  experiment: viaplane_var_computer
  expert: computer
  protocol_single: viapoint_advancedx_var_single
  protocol_multi: viapoint_advancedx_var_multi
  n_trials: 20
  master_seed: 1
  n_updates: 49
  n_initial: 8
  n_jobs: -1
  scheduler: ""
  w_point: 1.0
  w_plane: 2.0              # the advancedx-var results were produced with w_plane = 2 (facts 9.1 item 3)
  tol_single: 0.01           # facts 0
  tol_multi: 0.01
  sigma_single: 0.004
  sigma_multi: 0.0032
  noise_single: gaussian
  noise_multi: gaussian
  use_sessions: false
  baseline_w_point: 1.0
  baseline_master_seed: 1
  baseline_n_trials: 20
  baseline_w_plane: 3.0
