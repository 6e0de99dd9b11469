# Chapter 5: segmentation (Fig. 5-1), the two reward-model layouts, segmented EPD, and one run of each learner
# on the viapoint task with its convergence plot (Figs. 6-5, 6-6) and the multi-GP reward surfaces (Fig. 6-7).
full:
  master_seed: 1            # each learner's run is trial 0 of this master seed
  n_updates: 49             # policy updates per run (facts 4.4)
  task: viapoint            # task of the runs (thesis 6-3)
  variance_features: false  # segment means only (thesis 6-3)
  n_initial: 8              # initial demonstrations (facts 5.2)
  tol_single: 0.1           # EPD threshold lambda_a, single GP (facts 0, viapoint_single)
  tol_multi: 0.1            # EPD threshold lambda_a, multi GP (facts 0, viapoint_multi)
  sigma_single: 0.004       # rating noise scale, single-GP computer expert (facts 0)
  sigma_multi: 0.004        # rating noise scale, multi-GP computer expert (facts 0)
  noise_single: uniform     # VPSingleSegmentExpert: sigma * U(0, 1) (facts 2.3, 9.2 item 5)
  noise_multi: gaussian     # VPMultiSegmentExpert: sigma * N(0, 1), viapoint segment only
