# Section 6-4-1 / Table 6-4, Figs. 6-13 ... 6-17: viapoint + viaplane task, computer expert.
# Original protocols viapoint_advancedx_single.m and viapoint_advancedx_multi.m (facts 0).
full:
  experiment: viaplane_computer
  expert: computer
  protocol_single: viapoint_advancedx_single
  protocol_multi: viapoint_advancedx_multi
  n_trials: 20
  master_seed: 1
  n_updates: 49
  n_initial: 8
  n_jobs: -1
  scheduler: ""
  w_point: 1.0              # VPAdvancedX*Expert at HEAD: 1 and 1 (facts 2.3)
  w_plane: 1.0
  tol_single: 0.008           # facts 0
  tol_multi: 0.01
  sigma_single: 0.004
  sigma_multi: 0.0032       # per objective term (facts 0, 9.2 item 6)
  noise_single: gaussian
  noise_multi: gaussian
  use_sessions: false
  baseline_w_point: 1.0
  baseline_master_seed: 1
  baseline_n_trials: 20
  baseline_w_plane: 3.0     # StaticVPAdvancedRewardModel (facts 2.4)
