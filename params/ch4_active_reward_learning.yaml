# Chapter 4: the GP reward model on rated rollouts (bounded ML-II search, cvxpy trust region vs L-BFGS-B)
# and expected policy divergence for one batch of the chapter 5 single-GP learner (Fig. 4-2).
full:
  master_seed: 1          # EPD section: trial 0 of this master seed, the chapter 5 single-GP run
  task: viapoint          # task rated by the computer expert
  tol: 0.1                # EPD threshold lambda_a (facts 0, viapoint_single)
  n_initial: 8            # initial demonstrations D_0 (facts 5.2)
  sigma_expert: 0.004     # rating noise scale (facts 0)
  expert_noise: uniform   # the original viapoint single-GP expert: sigma * U(0, 1) (facts 2.3, 9.2 item 5)
  n_rated: 30             # rated rollouts of the larger GP data sets (the first n_initial are D_0)
  n_held_out: 30          # rollouts with a noiseless true return, to test the fit
  n_restarts: 4           # extra random starts of the second search of each data set
  gp_max_iter: 200        # iterations per start
tiny:
  n_rated: 16
  n_held_out: 10
  n_restarts: 1
