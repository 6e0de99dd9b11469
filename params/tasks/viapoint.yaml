# The thesis's viapoint task (Sections 1-1, 6-1-1; facts §2): pass v = (0.3, 0.6) m at sample 300 (t = 3 s).
# The same numbers as the constants of sarl_lib/tasks.py (tests/test_tasks.py checks they agree).
title: pass v = (0.3, 0.6) m at t = 3 s
viapoints:
  - {x: 0.3, y: 0.6, sample: 300}
plane: null
segments: [[1, 200], [201, 400], [401, 600], [601, 800]]   # four equal time segments (thesis 5-1-1)
weights: {point: 1.0, plane: 1.0}
singularity: null          # VPSingleSegmentExpert / VPMultiSegmentExpert: no penalty
