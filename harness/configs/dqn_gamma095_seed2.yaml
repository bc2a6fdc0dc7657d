# Seed 2 of attempt 9 (dqn_gamma095.yaml, which is seed 0): gamma 0.95 is judged across seeds.
base: dqn_gamma095.yaml
seed: 2
out: runs/train/dqn_gamma095_seed2
