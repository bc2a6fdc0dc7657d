# Attempt 5 (results/ANALYSIS.md): the literal reading (dqn_literal.yaml) with epsilon
# falling linearly from 1.0 to the paper's 0.1 over the first tenth of training (15,872
# steps) instead of 0.1 from the start; the training frequency stays SB3's default
# (train_freq 4, gradient_steps 1). With dqn_literal.yaml and dqn.yaml it separates the two
# changes attempt 6 made at once. The greedy policy is evaluated every 10,000 steps.
# Based on dqn_gamma0995.yaml (the paper's gamma 0.995, what dqn.yaml had when this was trained).
base: dqn_gamma0995.yaml
train_freq: 4
gradient_steps: 1
out: runs/train/dqn_explore
