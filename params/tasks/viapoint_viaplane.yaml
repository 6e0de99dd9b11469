# The thesis's two-objective task (Sections 1-1, 6-1-1; facts §2): the viapoint, then the viaplane x = 0.5 m
# over samples 601..800, and a penalty when the tool reaches beyond 0.9 m (near the stretched-out arm).
# The same numbers as the constants of sarl_lib/tasks.py (tests/test_tasks.py checks they agree).
title: pass v = (0.3, 0.6) m at t = 3 s and stay on x = 0.5 m from 6 to 8 s
viapoints:
  - {x: 0.3, y: 0.6, sample: 300}
plane: {x: 0.5, first: 601, last: 800}
segments: [[1, 200], [201, 400], [401, 600], [601, 800]]
weights: {point: 1.0, plane: 1.0}
singularity: {penalty: 10.0, radius: 0.9}
