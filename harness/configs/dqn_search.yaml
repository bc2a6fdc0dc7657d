# Attempt 7 (results/ANALYSIS.md): against the two failures PTZ-v0's 3-d state cannot express.
# - A lost target is the single state (0, 0, 0): a deterministic policy repeats one action
#   until it sees the target again, so it finds a target on that side only (the ablation's
#   "target lost" scene puts it on either side at random: 60% at most, against the 90% goal).
# - Dithering left/right on far targets: the state does not say which way it just moved.
# PTZSearch-v0 adds the detected flag, the zoom, the last action and how far the camera has
# panned and tilted since the episode began (its own encoders), enough to sweep one way and
# come back; and a fifth of the training episodes start aimed just past the target, as the
# target-lost scene does, so that searching is something it meets. Otherwise dqn.yaml:
# same budget, seed, settings and scenario distribution. DQNPolicy builds the same features
# in every suite, so it is evaluated on the same PTZ-v0 episodes as the rest.
# Based on dqn_gamma0995.yaml (the paper's gamma 0.995, what dqn.yaml had when this was trained).
base: dqn_gamma0995.yaml
env_id: PTZSearch-v0
scenarios:
  away_prob: 0.2
out: runs/train/dqn_search
