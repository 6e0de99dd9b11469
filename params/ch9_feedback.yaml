# Chapter 9: which feedback buys the most accuracy per query (issue 19): ratings (chapter 6's trials),
# comparisons, mixed, mixed per unit cost, on chapter 6's computer-expert runs named below, single and multi
# GP, 20 trials per variant. Every other setting (lambda_a, rating noise, task weights) is the chapter-6 run's,
# read from params/ch6_experiments/<experiment>.yaml under the same profile, so the ratings-only variants are
# exactly chapter 6's trials (read from the trial cache).
full:
  n_trials: 20                  # trials per variant (issue 19: 20 each)
  master_seed: 1                # chapter 6's: the ratings-only variants are its trials
  n_updates: 49
  n_initial: 8
  n_jobs: -1
  scheduler: ""
  feedback_experiments: [viapoint_computer, viaplane_computer]  # Table 6-2's and Table 6-4's settings
  feedback_variants: [ratings, comparisons, mixed, mixed_cost]
  target_distance: 0.01         # 1 cm: queries until the validation rollout first comes this close
  # ASSUMED seconds per query [rating, comparison] (no recorded session times its queries yet): a rollout
  # lasts 8 s; a rating watches it and places it on a 0-10 scale, a comparison watches two side by side and
  # picks one. Replaced by measured seconds per query kind once recorded sessions hold them.
  assumed_cost: [10.0, 12.0]
