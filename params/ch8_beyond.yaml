# Chapter 8: the thesis's open questions (Section 7-3, and Table 6-2's single-GP query count), 20 trials per
# variant. Every other setting (lambda_a, rating noise, task weights) is the chapter-6 run's named below, read
# from params/ch6_experiments/<experiment>.yaml under the same profile, so each question's "thesis" variant
# is exactly chapter 6's trials (read from the trial cache).
full:
  n_trials: 20                  # trials per variant (issue: 20 each)
  master_seed: 1                # chapter 6's: the thesis variants are its trials
  n_updates: 49
  n_initial: 8
  n_jobs: -1
  scheduler: ""
  remedy_experiments: [viaplane_computer, viaplane_var_computer]  # question 1: multi GP on both
  baseline_experiment: viapoint_computer                          # questions 2 and 3
  random_fractions: [0.1, 0.25] # share of the active queries drawn at random (see the notebook)
  weight_floor: 0.1             # computer expert's weight of a segment without an objective term
  interrupt_probability: 0.5    # per policy update in which the learner asks (it asks in few)
  gp_max_evals: 100             # the original's gpml minimize, length -100 (facts 6.3)
