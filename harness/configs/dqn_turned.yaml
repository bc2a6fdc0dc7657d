# Attempt 8 (results/ANALYSIS.md): PTZSearch-v0 without the last action's one-hot. Attempts 4
# (PTZExtended-v0) and 7 (PTZSearch-v0) both carried the one-hot, and both learned a good
# training curve but a greedy policy that never zooms in; PTZTurned-v0 keeps what a search
# needs (the detected flag, the zoom, how far the camera has panned and tilted since the
# episode began) and drops the one-hot, to tell which of the two is to blame. Otherwise
# attempt 7's settings: dqn.yaml's budget, seed and scenario distribution, and a fifth of the
# training episodes aimed just past the target.
# Based on dqn_gamma0995.yaml (the paper's gamma 0.995, what dqn.yaml had when this was trained).
base: dqn_gamma0995.yaml
env_id: PTZTurned-v0
scenarios:
  away_prob: 0.2
out: runs/train/dqn_turned
