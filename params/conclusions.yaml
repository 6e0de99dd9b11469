# The report's prose that is data, not code: the thesis's conclusions that chapter 7 checks, why a reproduced
# number can differ from the thesis's, and the points where the thesis's text and the original code differ
# (with what this project follows). Read by sarl_lib.report.prose, the one module that reads this file; no
# notebook runs from it.
#
# conclusions: one entry per check, in the order of the report (the check functions of
#   sarl_lib.report.conclusions carry the same keys):
#   claim    what the thesis concludes
#   thesis   where it says so (sections)
#   rule     how the measured numbers decide the verdict ({name} fields are filled from `numbers`)
# numbers: constants the rules use, each with where it comes from.
# rule_without_person: the rule of the claims about people when only the simulated rater answered.
# why_different: shown beside the flagged numbers (chapter 7 and the index page).
# discrepancies: point, what the thesis says, what the original code does, which one this project follows
#   (thesis | original code | both agree | neither) and how.

numbers:
  # the largest mean viapoint distance of a SARL method in the thesis's computer-expert tables [m]: what the
  # thesis itself calls "reasonable accuracy" (Table 6-4, single GP)
  reasonable_distance: 4.18e-2
  # "rarely": at most this share of all SARL trials above 50 queries
  rarely_share: 0.25
  # the share of a multi-GP trial's active queries in its most-queried segment that counts as "focuses"
  focus_share: 0.75

rule_without_person: needs recorded sessions of a person

conclusions:
  accuracy:
    claim: SARL teaches end-effector tasks with reasonable accuracy
    thesis: 7-2
    rule: every mean <= {reasonable_distance:g} m, the largest SARL mean of the thesis's computer tables
  queries_rarely_above_50:
    claim: The number of expert queries rarely exceeds 50
    thesis: 7-2
    rule: "'rarely': at most a quarter of all SARL trials above 50"
  rollouts:
    claim: Fewer than 250 rollouts for every experiment
    thesis: 6-2, 7-2
    rule: at most 250 rollouts per trial; 'partly' if only without the initial demonstrations
  viapoint_single_vs_multi:
    claim: 'Viapoint task: the single GP is as accurate with significantly fewer queries than the multi GP'
    thesis: 6-3-1, 7-2
    rule: Welch t > 2 for fewer queries; distance not significantly worse (t < 2)
  segments_vs_whole:
    claim: 'Two-objective task: rating segments performs similarly to rating whole trajectories'
    thesis: 7-2
    rule: '|Welch t| < 2 for every measure'
  single_less_accurate_fewer_queries:
    claim: Overall the single GP tracks less accurately but uses fewer queries than the multi GP
    thesis: 7-1
    rule: both in all three
  multi_fewer_during_learning:
    claim: During learning (initial demonstrations aside) the multi GP asks fewer queries than the single GP
    thesis: 6-3-1, 6-4-1
    rule: multi mean < single mean in every computer experiment
  pibb_better:
    claim: PI^BB on the programmed return tracks better than either SARL method
    thesis: 6-3-1, 6-4-1
    rule: PI^BB mean below both SARL means on every measure
  variance_features_help:
    claim: Variance features lower the viaplane SSE and the viapoint distance (computer expert)
    thesis: 6-5-1
    rule: lower means for both methods on both measures
  acquisition_focuses:
    claim: The segmented acquisition function focuses on one segment and ignores others
    thesis: 6-5-2, 7-3
    rule: share >= 75 %
  human_beats_computer:
    claim: A human expert outperforms the computer expert on the viapoint task
    thesis: 6-3-2, 7-2
    rule: compare with the computer-expert table
  variance_features_human:
    claim: Variance features do not help a human expert
    thesis: 6-5-2
    rule: compare with the computer-expert table

why_different: >-
  A reproduced mean can leave the thesis's mean ± std for reasons that are not sampling: (1) the arm is simulated
  by pybullet with correct physics, while the original integrated its own equations of motion with a factor-2 gravity
  term and used a quirky controller and a 1 mm-step IK (facts §9.3, §10.1; the initial rollout differs in the 4th
  digit, the learners adapt to whichever plant they get); (2) the GP hyperparameters are searched to the optimum
  within documented bounds, while the original ran gpml's conjugate-gradient minimize for at most 100 evaluations
  with only a lower clamp (facts §6.3): different models ask different queries; (3) the query loop follows the thesis's
  Algorithms 2/3 (stop when the best candidate is already rated), the original continued with the next candidate
  (facts §5.3); (4) the thesis's columns are themselves samples of 20 runs (or of 2, facts §5.7), so a mean differs
  from another 20-run mean by about std/sqrt(10) by chance alone; the last column of the list compares the difference
  with the standard error of the thesis's mean.
discrepancies:
- point: Trials per experiment
  thesis: twenty attempts (6-3-1)
  original: 2 at HEAD, 20 in March 2017 (facts §5.7)
  follows: thesis
  detail: n_trials = 20 in every computer-expert run and in the PI^BB baselines
- point: Viapoint term of the return
  thesis: Euclidean distance -||x_t - x_v|| (6-1-1)
  original: squared distance -||p_300 - v||^2 (facts §2.3)
  follows: original code
  detail: tasks.true_return; the tables report the plain distance, as the thesis
- point: Rating noise of the viapoint single-GP expert
  thesis: zero-mean Gaussian (6-1-1)
  original: sigma * U(0, 1), biased, mean sigma/2 (facts §2.3, §9.2 item 5)
  follows: original code
  detail: 'noise_single: uniform in viapoint_computer; Gaussian in all other computer experts'
- point: Noise level of the multi-GP two-objective experts
  thesis: not given
  original: sigma = 0.0032 per objective term, 0.004 elsewhere (facts §0)
  follows: original code
  detail: sigma_multi = 0.0032 in viaplane_computer and viaplane_var_computer
- point: Segments without an objective
  thesis: not stated
  original: rated exactly 0, no noise (facts §2.3, §9.2 item 6)
  follows: original code
  detail: experts.ComputerExpert
- point: Objective weights, two-objective computer expert
  thesis: a weight parameter per objective, values not given (6-4-1)
  original: w_point = w_plane = 1 at HEAD (facts §2.3)
  follows: original code
  detail: w_point = w_plane = 1 in viaplane_computer
- point: Plane weight of the variance-feature experiments
  thesis: the 6-4 computer expert is reused (6-5-1)
  original: the advancedx-var results were produced with w_plane = 2 (facts §9.1 item 3)
  follows: original code
  detail: >-
    w_plane = 2 in viaplane_var_computer, so Table 6-6 is compared with what produced it; the 6-4 vs 6-6 comparison
    then changes the weight as well as the features (chapter 7, check 9)
- point: PI^BB baseline of the two-objective task
  thesis: PI^BB with the computer expert as return (6-3-1)
  original: 'StaticVPAdvancedRewardModel: w_plane = 3, per-segment penalty (facts §2.4, §9.1 item 4)'
  follows: original code
  detail: baseline_w_plane = 3 (the chapter-2 runs, reused)
- point: Exploration noise
  thesis: variance Sigma_eps = diag(100, 100) (Table 6-1)
  original: standard deviation 100 (facts §4.1)
  follows: original code
  detail: PIBBConfig.std = 100
- point: EPD threshold lambda_a
  thesis: only 'increased' for the human expert (6-3-2)
  original: >-
    1e-1, 1e-1, 8e-3, 1e-2, 1e-2, 1e-2 (computer); 1e-1, 1e-1, 1e-1, 3e-2, 1e-1, 5e-2 (manual) (facts §0)
  follows: original code
  detail: tol_single / tol_multi of each params/ch6_experiments file
- point: Number of expert queries
  thesis: '''Initial number'' and ''Average number'' rows (Tables 6-2 ...)'
  original: the summary counts the initial demonstrations in (facts §7.2, §9.5 item 12)
  follows: both agree
  detail: n_queries includes the 8 (single) / 32 (multi) initial ratings
- point: Viaplane SSE of the tables
  thesis: sum over tau_plane, the plane samples (6-1-1)
  original: the summary sums samples 600-800 (201), the expert 601-800 (facts §7.2, §9.5 item 13)
  follows: original code
  detail: 'tables: 600-800; the expert and the per-experiment details table: 601-800'
- point: EPD sigma points
  thesis: posterior mean +- 'variance' (4-4-1)
  original: predictive std including the likelihood noise (facts §5.4, §9.4 item 10)
  follows: original code
  detail: reward_models.SegmentGP.hypothetical_means
- point: Query loop
  thesis: arg max over the batch; stop when it is already in D or below lambda_a (Alg. 2/3 lines 11-17)
  original: the queried candidate is removed and the loop continues with the rest (facts §5.3)
  follows: thesis
  detail: learner.Learner._nominee_loop
- point: '''Already in D'' for the multi GP'
  thesis: 'tau_+^(i) not in D^(i): per segment (Alg. 3 line 12)'
  original: 'in any segment''s D: a rollout is never queried for a second segment (facts §5.6)'
  follows: thesis
  detail: learner.Learner._in_demonstrations
- point: GP kernel
  thesis: squared exponential (4-3)
  original: covSEard; the protocols' 'quadratic' is dead (facts §9.1 item 1)
  follows: both agree
  detail: 'gp: ARD squared exponential, hyperparameters re-initialised from the data before every fit'
- point: Plant
  thesis: a 2-link arm (1-1)
  original: own equations of motion with a factor-2 gravity term (facts §9.3 item 7)
  follows: neither
  detail: pybullet with correct physics (the bug cannot be kept); 4 sub-steps
- point: Controller and IK
  thesis: not described
  original: C~(1,2) with sin q1; IK in fixed 1 mm Jacobian steps (facts §1.5, §1.6, §9.3)
  follows: neither
  detail: ArmConfig(controller_quirk=False, ik='analytic'); both quirks are options
- point: Singularity penalty
  thesis: not described
  original: -10 once per trajectory (single) or per segment (multi) (facts §2.3)
  follows: original code
  detail: tasks.true_return / true_segment_returns
- point: Policy updates
  thesis: '''250 rollouts or less'' (6-2)'
  original: '49 updates: 10 + 48 x 5 = 250 rollouts, plus 8 initial demonstrations for SARL = 258 (facts §4.4)'
  follows: original code
  detail: PIBBConfig.n_updates = 49; chapter 7 check 3
- point: Time of sample k
  thesis: viapoint at t = 3 s
  original: stored after step k, plotted at (k - 1) dt (facts §9.3 item 9)
  follows: neither
  detail: 'plotting: sample k at k dt (the viapoint sample 300 at 3.00 s)'
- point: Human expert
  thesis: the author, one session per method (6-3-2 ...)
  original: manual rating windows (facts §8)
  follows: neither
  detail: recorded sessions (ratings/) when present, else a simulated rater, labelled 'simulated'

# captions of the report's figures: chapters 1-5 by file name; chapter 6 by figure kind (the experiment's
# section and the thesis's figure number are added), "learning-curves" for ch6-<experiment>-learning-curves.
captions:
  fig-1-1-detour: "Fig. 1-1: PI^BB on the bare viapoint return -||p_300 - v||^2 reaches the viapoint by a detour: nothing rewards a short path."
  fig-1-2-viapoint-task: "Fig. 1-2: the viapoint task (pass v = (0.3, 0.6) m at t = 3 s) with the initial policy theta = 0."
  fig-1-3-viaplane-task: "Fig. 1-3: the viapoint task with the viaplane (x = 0.5 m over samples 601-800) and the initial policy."
  ch2-learning-curves: "PI^BB on the true return: error -R_true of the validation rollout after every update, mean ± std over runs, both tasks."
  ch2-learning-curves-viapoint-distance: "PI^BB on the true return: viapoint distance of the validation rollouts, with the thesis's final mean (Tables 6-2, 6-4)."
  ch2-trajectories-viapoint: "PI^BB result on the viapoint task: final noiseless trajectories, mean ± std over runs."
  ch2-trajectories-viapoint_viaplane: "PI^BB result on the viapoint + viaplane task: final noiseless trajectories, mean ± std over runs."
  ch3-segment-features: "Segment features (mean x, mean y of four equidistant segments) of a few exploration rollouts (thesis 5-1-1, 5-1-2)."
  ch3-return-vs-features: "The hand-coded return against each segment feature: only the segment holding the viapoint (segment 2) matters."
  ch4-gp-fit: "A GP reward model (thesis 4-3) fitted to rated rollouts: prediction ± std against the held-out true returns, both hyperparameter searches."
  fig-4-2-epd: "Fig. 4-2: expected policy divergence of every rollout of one batch (single GP), the sigma points and the query asked."
  fig-5-1-segmentation: "Fig. 5-1: equidistant time segmentation (4 segments) of the initial policy and the segment features."
  ch5-segment-epd: "Segmented EPD (thesis 5-3, Algorithm 3): the EPD of every rollout and segment of one batch of the multi-GP learner."
  ch5-epd-multi: "EPD of the multi-GP learner over one batch, best segment per rollout."
  ch5-convergence-single: "One run (chapter 5) of the single GP reward model against the true return (compare Fig. 6-5)."
  ch5-convergence-multi: "One run (chapter 5) of the multi GP reward model against the true return, per segment (compare Fig. 6-6)."
  ch5-reward-surfaces-multi: "One run (chapter 5): the multi GP's segment models after learning (compare Fig. 6-7)."
  ch5-final-trajectories: "Final noiseless rollout of one run of each learner (compare Figs. 6-3, 6-4: twenty runs)."
  trajectories-single: "final noiseless trajectories of the single-GP learner (rating whole trajectories), mean ± std over trials, beside PI^BB on the programmed return"
  trajectories-multi: "final noiseless trajectories of the multi-GP learner (rating segments), mean ± std over trials, beside PI^BB on the programmed return"
  convergence-single: "convergence of the single GP reward model: its return of each update's validation rollout (± predictive std) against the true return or the expert's, for the typical trial"
  convergence-multi: "convergence of the multi GP reward model, one panel per segment, for the typical trial"
  reward-surfaces-multi: "the multi GP's segment models after learning: posterior mean over (mean x, mean y), rated rollouts marked"
  learning-curves: "learning curves of the three methods over all trials: viapoint distance (and viaplane SSE) of each update's validation rollout, mean ± std"
