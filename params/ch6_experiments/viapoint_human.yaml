# Section 6-3-2 / Table 6-3, Figs. 6-8 ... 6-12: viapoint task, human expert (one session per method in the thesis).
# Manual protocols viapoint_single and viapoint_multi (sarl_lib.sessions.MANUAL_PROTOCOLS, facts 0). Recorded sessions of
# these protocols under ratings/ are used when present; otherwise the simulated rater stands in, labelled
# "simulated" in every table and figure.
full:
  experiment: viapoint_human
  expert: simulated_human   # stands in for a person where no session is recorded
  protocol_single: viapoint_single
  protocol_multi: viapoint_multi
  n_trials: 1               # one trial per method, as the thesis
  master_seed: 1
  n_updates: 49
  n_initial: 8
  n_jobs: -1
  scheduler: ""
  w_point: 1.0              # the simulated rater's task (a person weighs by judgement)
  w_plane: 1.0
  tol_single: 0.1           # lambda_a of the manual protocol (facts 0)
  tol_multi: 0.1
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
