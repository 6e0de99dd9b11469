# An example of your own task (docs/your-own-task.md): the thesis's viapoint, passed at sample 400 (t = 4 s)
# instead of 300 -- the last sample of segment 2 (201..400), on its boundary with segment 3. A multi-segment
# expert rates the viapoint in segment 2 only, but how the tool gets there is shaped across both segments:
# fixed segments should struggle here, the single GP (whole trajectories) should not.
title: pass v = (0.3, 0.6) m at t = 4 s, on the boundary of segments 2 and 3
viapoints:
  - {x: 0.3, y: 0.6, sample: 400}
plane: null
segments: [[1, 200], [201, 400], [401, 600], [601, 800]]
weights: {point: 1.0, plane: 1.0}
singularity: null
