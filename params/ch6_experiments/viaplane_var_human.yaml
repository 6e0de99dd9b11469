# Section 6-5-2 / Table 6-7, Figs. 6-27 ... 6-30: viapoint + viaplane, variance features, human expert (one session per method in the thesis).
# Manual protocols advancedx_var_single and advancedx_var_multi (sarl_lib.sessions.MANUAL_PROTOCOLS, facts 0). Recorded sessions of
# these protocols under ratings/ are used when present; otherwise the simulated rater stands in, labelled
# "simulated" in every table and figure.
full:
  experiment: viaplane_var_human
  expert: simulated_human   # stands in for a person where no session is recorded
  protocol_single: advancedx_var_single
  protocol_multi: advancedx_var_multi
  n_trials: 1               # one trial per method, as the thesis
  master_seed: 1
  n_updates: 49
  n_initial: 8
  n_jobs: -1
  scheduler: ""
  w_point: 1.0              # the simulated rater's task (a person weighs by judgement)
  w_plane: 1.0
  tol_single: 0.1           # lambda_a of the manual protocol (facts 0)
  tol_multi: 0.05
  sigma_single: 0.3         # judgement noise on the rater's 0-10 scale
  sigma_multi: 0.3
  noise_single: gaussian
  noise_multi: gaussian
  use_sessions: true        # recorded sessions (ratings/*.jsonl) of these protocols replace the simulated rater
  baseline_w_point: 1.0
  baseline_master_seed: 1
  baseline_n_trials: 20
  baseline_w_plane: 3.0
quick:
  n_trials: 1
tiny:
  n_trials: 1
