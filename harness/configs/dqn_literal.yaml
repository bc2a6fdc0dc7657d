# The paper's DQN hyperparameters read literally, as dqn.yaml was before attempt 6
# (results/ANALYSIS.md): epsilon 0.1 from the first step, and SB3's default training
# frequency (train_freq 4, gradient_steps 1: one update per 8 transitions with two envs,
# about 20,000 updates, the target network synced every 12 of them). Its training success
# rate stayed near 0.4 from step 15,000 on. Kept as the attempts' reference row.
# Based on dqn_gamma0995.yaml (the paper's gamma 0.995, what dqn.yaml had when this was trained).
base: dqn_gamma0995.yaml
exploration_initial_eps: null
train_freq: 4
gradient_steps: 1
eval_every: 0
out: runs/train/dqn_literal
