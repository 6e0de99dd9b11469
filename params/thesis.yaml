# The thesis's experiment catalogue and the protocols of its human-expert sessions: data, not parameters.
# Read by sarl_lib.thesis (the one module that reads the thesis's data files); no notebook runs from it.
#
# experiments: one chapter-6 experiment per key (the name of its run, params/ch6_experiments/<key>.yaml, and
#   of its record, report/results/<key>.json):
#   section        thesis section ("6-3-1")
#   title          the section's subject
#   table          the thesis's results table ("table-6-2")
#   first_figure   N of the first of its figures: trajectories single (N) and multi (N+1), convergence single
#                  (N+2) and multi (N+3), reward surfaces of the multi GP (N+4, only without variance features)
#   task, variance_features, human   what it runs
#   claim          what the thesis says about it (Markdown)
#
# protocols: the six human-expert ("manual") protocols of the original code, one per key:
#   original       the original protocol file it mirrors
#   task           viapoint (thesis 6-3) or viapoint_viaplane (6-4, 6-5)
#   reward         single (whole trajectories are rated) or multi (single segments are rated)
#   variance_features   segment variances as extra features (thesis 6-5)
#   tol            the EPD threshold lambda_a of the manual variant (raised for human rating noise, 6-3-2)
#   title          a one-line description for menus

experiments:
  viapoint_computer:
    section: 6-3-1
    title: Viapoint task, computer expert
    table: table-6-2
    first_figure: 3
    task: viapoint
    variance_features: false
    human: false
    claim: 'Both SARL learners teach the viapoint task from ratings alone, approaching the viapoint from above (the
      DMP''s goal lies below it). The single GP is the better choice here: a smaller average distance and significantly
      fewer queries in total, although the multi GP needs fewer *during* learning (its 32 initial segment ratings
      dominate). Both reward models follow the true return without converging to it (Figs. 6-5, 6-6), which PI^BB
      does not mind. In the multi GP, segments 1, 3 and 4 stay zero functions and all further queries go to segment
      2 (Fig. 6-7). PI^BB on the programmed return is still significantly better.'
  viapoint_human:
    section: 6-3-2
    title: Viapoint task, human expert
    table: table-6-3
    first_figure: 8
    task: viapoint
    variance_features: false
    human: true
    claim: 'With the author as expert (lambda_a raised for human rating noise) the viapoint is tracked more accurately
      than with the computer expert: the expert''s reward has a steeper gradient around the viapoint (Fig. 6-12).
      The multi GP needs more queries, mainly for its initial demonstrations, and tracks slightly better; PI^BB
      is still an order of magnitude better.'
  viaplane_computer:
    section: 6-4-1
    title: Viapoint + viaplane task, computer expert
    table: table-6-4
    first_figure: 13
    task: viapoint_viaplane
    variance_features: false
    human: false
    claim: With two objectives the multi GP tracks both better than the single GP, whose viapoint spread is much
      larger and whose model overestimates returns and needs severe corrections (Fig. 6-15); the multi GP learns
      more stably (Fig. 6-16) and its segment 4 shows the viaplane as an optimal line (Fig. 6-17). The single GP
      still needs fewer queries in total, the multi GP fewer during learning. PI^BB tracks best, by an order of
      magnitude on the viaplane.
  viaplane_human:
    section: 6-4-2
    title: Viapoint + viaplane task, human expert
    table: table-6-5
    first_figure: 18
    task: viapoint_viaplane
    variance_features: false
    human: true
    claim: A human expert can teach the two-objective task as well; here the single GP gives the better trajectory
      and the multi GP needs fewer queries. The multi GP queries segments in batches (first segment 4, then segment
      2). The two trials shown are exceptionally good; there is an element of chance, and the expert must balance
      the two objectives' rating scales.
  viaplane_var_computer:
    section: 6-5-1
    title: Viapoint + viaplane task with variance features, computer expert
    table: table-6-6
    first_figure: 23
    task: viapoint_viaplane
    variance_features: true
    human: false
    claim: 'Adding each segment''s variance of x and y to the features improves the computer-expert results: the
      viaplane SSE drops significantly against Section 6-4, the viapoint distance drops too (especially for the
      single GP), and the queries increase slightly. The multi GP learns the reward much more accurately than the
      single GP, whose GP now has 16 inputs (Figs. 6-25, 6-26).'
  viaplane_var_human:
    section: 6-5-2
    title: Viapoint + viaplane task with variance features, human expert
    table: table-6-7
    first_figure: 27
    task: viapoint_viaplane
    variance_features: true
    human: true
    claim: 'With a human expert the variance features do not help: rating flatness as well as closeness to the plane
      is hard for a person, tracking and query numbers are worse than in Section 6-4-2, and the multi GP puts most
      of its queries in segment 2.'
protocols:
  viapoint_single:
    original: viapoint_single_manual.m
    task: viapoint
    reward: single
    variance_features: false
    tol: 0.1
    title: viapoint, single GP (rate whole trajectories) - thesis 6-3-2
  viapoint_multi:
    original: viapoint_multi_manual.m
    task: viapoint
    reward: multi
    variance_features: false
    tol: 0.1
    title: viapoint, multi GP (rate segments) - thesis 6-3-2
  advancedx_single:
    original: viapoint_advancedx_single_manual.m
    task: viapoint_viaplane
    reward: single
    variance_features: false
    tol: 0.1
    title: viapoint + viaplane, single GP (rate whole trajectories) - thesis 6-4-2
  advancedx_multi:
    original: viapoint_advancedx_multi_manual.m
    task: viapoint_viaplane
    reward: multi
    variance_features: false
    tol: 0.03
    title: viapoint + viaplane, multi GP (rate segments) - thesis 6-4-2
  advancedx_var_single:
    original: viapoint_advancedx_var_single_manual.m
    task: viapoint_viaplane
    reward: single
    variance_features: true
    tol: 0.1
    title: viapoint + viaplane, variance features, single GP (rate whole trajectories) - thesis 6-5-2
  advancedx_var_multi:
    original: viapoint_advancedx_var_multi_manual.m
    task: viapoint_viaplane
    reward: multi
    variance_features: true
    tol: 0.05
    title: viapoint + viaplane, variance features, multi GP (rate segments) - thesis 6-5-2
