# Numbers published in the thesis "Segmented active reward learning" (MSc thesis, R. Olsthoorn), by table.
# Data, not parameters: the notebooks print them beside this project's results. Keys of a column are the
# names of the measures in sarl_lib.runs.measures.summarize(); the thesis gives the viaplane SSE the unit "m"
# although a sum of squared distances is in m^2.

table-6-1:
  caption: "Design parameters PI^BB."
  # keys: the field of sarl_lib.pibb.PIBBConfig the row corresponds to
  rows:
    n_new: {measure: "Samples per iteration", value: 5, unit: "-"}
    n_reuse: {measure: "Number of reused samples", value: 5, unit: "-"}
    std: {measure: "Exploration noise variance Sigma_eps", value: 100, unit: "-",
          note: "diag(100, 100) in the thesis; the original code uses 100 as the standard deviation (facts 4.1)"}
    anneal: {measure: "Noise annealing factor lambda_eps", value: 0.95, unit: "-"}
    min_anneal: {measure: "Minimum noise annealing", value: 0.1, unit: "-"}
    h: {measure: "Relative return scaling h", value: 10, unit: "-"}

table-6-2:
  caption: "Results of segmented active reward learning and PI^BB applied to a viapoint task using a computer expert."
  task: viapoint
  # one row per measure of the thesis's table, in its order: [measure, unit, key of the columns below]
  rows:
    - ["Average distance viapoint", "m", viapoint_distance_mean]
    - ["Standard deviation distance viapoint", "m", viapoint_distance_std]
    - ["Initial number expert queries", "-", n_initial_queries]
    - ["Average number expert queries", "-", n_queries_mean]
    - ["Standard deviation number expert queries", "-", n_queries_std]
  columns:
    single_gp: {viapoint_distance_mean: 1.5e-2, viapoint_distance_std: 1.21e-2, n_initial_queries: 8,
                n_queries_mean: 20.5, n_queries_std: 3.8}
    multi_gp: {viapoint_distance_mean: 2.3e-2, viapoint_distance_std: 2.08e-2, n_initial_queries: 32,
               n_queries_mean: 40.35, n_queries_std: 3.5}
    pibb: {viapoint_distance_mean: 7.5e-4, viapoint_distance_std: 4.9e-4, n_initial_queries: 0,
           n_queries_mean: 0, n_queries_std: 0}

table-6-3:
  caption: "Results of segmented active reward learning and PI^BB applied to a viapoint task using a human expert."
  task: viapoint
  # one trial per method (the PI^BB column is the twenty-run mean of Table 6-2)
  rows:
    - ["Distance viapoint", "m", viapoint_distance]
    - ["Initial number expert queries", "-", n_initial_queries]
    - ["Number expert queries", "-", n_queries]
  columns:
    single_gp: {viapoint_distance: 9.0e-3, n_initial_queries: 8, n_queries: 25}
    multi_gp: {viapoint_distance: 6.8e-3, n_initial_queries: 32, n_queries: 42}
    pibb: {viapoint_distance: 7.5e-4, n_initial_queries: 0, n_queries: 0}

table-6-4:
  caption: "Results of segmented active reward learning and PI^BB applied to a viapoint/viaplane task using a computer expert."
  task: viapoint_viaplane
  # the thesis prints the SSE's unit as m; a sum of squared distances is in m^2
  rows:
    - ["Average distance viapoint", "m", viapoint_distance_mean]
    - ["Standard deviation distance viapoint", "m", viapoint_distance_std]
    - ["Average SSE viaplane", "m^2", viaplane_sse_mean]
    - ["Standard deviation SSE viaplane", "m^2", viaplane_sse_std]
    - ["Initial number expert queries", "-", n_initial_queries]
    - ["Average number expert queries", "-", n_queries_mean]
    - ["Standard deviation number expert queries", "-", n_queries_std]
  columns:
    single_gp: {viapoint_distance_mean: 4.18e-2, viapoint_distance_std: 5.09e-2, viaplane_sse_mean: 4.9e-3,
                viaplane_sse_std: 5.7e-3, n_initial_queries: 8, n_queries_mean: 45.05, n_queries_std: 14.92}
    multi_gp: {viapoint_distance_mean: 2.00e-2, viapoint_distance_std: 1.14e-2, viaplane_sse_mean: 8.3e-3,
               viaplane_sse_std: 5.4e-3, n_initial_queries: 32, n_queries_mean: 52.2, n_queries_std: 9.35}
    pibb: {viapoint_distance_mean: 1.68e-2, viapoint_distance_std: 1.34e-2, viaplane_sse_mean: 1.70e-4,
           viaplane_sse_std: 1.9e-4, n_initial_queries: 0, n_queries_mean: 0, n_queries_std: 0}

table-6-5:
  caption: "Results of segmented active reward learning and PI^BB applied to a viapoint/viaplane task using a human expert."
  task: viapoint_viaplane
  # one trial per method (the RL column is the twenty-run mean of Table 6-4); SSE unit printed as m
  rows:
    - ["Distance viapoint", "m", viapoint_distance]
    - ["SSE viaplane", "m^2", viaplane_sse]
    - ["Initial number expert queries", "-", n_initial_queries]
    - ["Number expert queries", "-", n_queries]
  columns:
    single_gp: {viapoint_distance: 6.2e-3, viaplane_sse: 2.8e-3, n_initial_queries: 8, n_queries: 41}
    multi_gp: {viapoint_distance: 1.7e-2, viaplane_sse: 5.6e-3, n_initial_queries: 32, n_queries: 38}
    pibb: {viapoint_distance: 1.68e-2, viaplane_sse: 1.70e-4, n_initial_queries: 0, n_queries: 0}

table-6-6:
  caption: "Results of segmented active reward learning and PI^BB applied to a viapoint/viaplane task using a computer expert."
  task: viapoint_viaplane
  variance_features: true
  # Section 6-5: segment variances added to the features; the RL column repeats Table 6-4's
  rows:
    - ["Average distance viapoint", "m", viapoint_distance_mean]
    - ["Standard deviation distance viapoint", "m", viapoint_distance_std]
    - ["Average SSE viaplane", "m^2", viaplane_sse_mean]
    - ["Standard deviation SSE viaplane", "m^2", viaplane_sse_std]
    - ["Initial number expert queries", "-", n_initial_queries]
    - ["Average number expert queries", "-", n_queries_mean]
    - ["Standard deviation number expert queries", "-", n_queries_std]
  columns:
    single_gp: {viapoint_distance_mean: 2.79e-2, viapoint_distance_std: 1.35e-2, viaplane_sse_mean: 1.7e-3,
                viaplane_sse_std: 1.6e-3, n_initial_queries: 8, n_queries_mean: 49.5, n_queries_std: 15.25}
    multi_gp: {viapoint_distance_mean: 2.35e-2, viapoint_distance_std: 1.45e-2, viaplane_sse_mean: 1.0e-3,
               viaplane_sse_std: 1.5e-3, n_initial_queries: 32, n_queries_mean: 54.1, n_queries_std: 7.65}
    pibb: {viapoint_distance_mean: 1.68e-2, viapoint_distance_std: 1.34e-2, viaplane_sse_mean: 1.70e-4,
           viaplane_sse_std: 1.90e-4, n_initial_queries: 0, n_queries_mean: 0, n_queries_std: 0}

table-6-7:
  caption: "Results of segmented active reward learning and PI^BB applied to a viapoint/viaplane task using a human expert."
  task: viapoint_viaplane
  variance_features: true
  # one trial per method (the RL column is the twenty-run mean of Table 6-4)
  rows:
    - ["Distance viapoint", "m", viapoint_distance]
    - ["SSE viaplane", "m^2", viaplane_sse]
    - ["Initial number expert queries", "-", n_initial_queries]
    - ["Total number expert queries", "-", n_queries]
  columns:
    single_gp: {viapoint_distance: 1.3e-3, viaplane_sse: 3.69e-2, n_initial_queries: 8, n_queries: 37}
    multi_gp: {viapoint_distance: 1.67e-2, viaplane_sse: 1.00e-2, n_initial_queries: 32, n_queries: 59}
    pibb: {viapoint_distance: 1.68e-2, viaplane_sse: 1.70e-4, n_initial_queries: 0, n_queries: 0}

original-figures:
  caption: "Numbers about the original MATLAB implementation, not printed in the thesis (docs/original-implementation.md §10.1): read from its committed result figures, and from a re-implementation of its model with one of its bugs corrected."
  initial_viapoint_sq_distance: 0.05777642   # -R_true of the initial noiseless rollout (theta = 0), every viapoint run
  initial_viaplane_sse: 0.025039             # plane term, samples 601..800, of the same rollout
  # the original's model with its factor-2 gravity term on joint 2 corrected (facts 10.1, sensitivity):
  initial_viapoint_sq_distance_gravity_fixed: 0.057859
  initial_viaplane_sse_gravity_fixed: 0.03298
