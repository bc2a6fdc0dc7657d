# Attempt 8 (results/ANALYSIS.md): dqn.yaml with the far road drawn three times as often
# (half the training scenes), against the retrained dqn's failure on the confidence suite.
# Its replay buffer at the end held a detected box smaller than 0.3 a_e (a far car at zoom 1,
# what the confidence suite starts from) in 2.7% of its transitions, median s_a 2.5, and its
# Q-values there differ by under 1% between actions: the state Table 1 tests is one it hardly saw.
# Same budget, seed, conditions and settings as dqn otherwise.
# Based on dqn_gamma0995.yaml (the paper's gamma 0.995, what dqn.yaml had when this was trained).
base: dqn_gamma0995.yaml
scenarios:
  routes: [near, medium, far, far, far, drive]
out: runs/train/dqn_far
