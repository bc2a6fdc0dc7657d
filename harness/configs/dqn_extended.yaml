# Attempt 4 (results/ANALYSIS.md): dqn.yaml on PTZExtended-v0, whose observation adds a
# detected flag, the zoom (0-1 over its range) and the last action to [s_x, s_y, s_a].
# Against the failures read from the 3-d state: the same box means different things at
# different zooms, and "nothing detected" is one point (0, 0, 0) whatever the camera did.
# Same budget, seed and scenario distribution as dqn; DQNPolicy builds the same features
# in every suite, so it is evaluated on the same PTZ-v0 episodes as the rest.
# Based on dqn_gamma0995.yaml (the paper's gamma 0.995, what dqn.yaml had when this was trained).
base: dqn_gamma0995.yaml
env_id: PTZExtended-v0
out: runs/train/dqn_extended
