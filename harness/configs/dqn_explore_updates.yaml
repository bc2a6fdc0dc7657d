# Attempt 6 (results/ANALYSIS.md): dqn_explore.yaml (epsilon from 1.0 down to the paper's 0.1
# over the first tenth of training) with one gradient step per transition instead of one per
# eight. The paper gives batch 256 and a target update every 100 steps but not how often the
# network is trained; SB3's default (train_freq 4, gradient_steps 1, here with two envs per
# step) gives about 20,000 updates in 158,720 steps, and the target network is synced every
# 12 of them. Here: train_freq 1 and gradient_steps 2 (two envs), about 158,720 updates, the
# target synced every 100. The dqn training's success rate stayed at 0.4 from step 15,000 on.
base: dqn_explore.yaml
train_freq: 1
gradient_steps: 2
out: runs/train/dqn_explore_updates
