# Chapter 3: the segment features of a few rollouts and the hand-coded return against them (thesis 3-2, 5-1).
full:
  seed: 1               # master seed: the exploration stream of trial 0 (the D_0 of the chapter 5 runs)
  task: viapoint        # task whose hand-coded return is shown
  n_examples: 3         # rollouts drawn with their segment features
  n_rollouts: 60        # rollouts in the return-versus-feature panels
