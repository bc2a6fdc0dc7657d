# Seed 2 of the full model (dqn.yaml, which is seed 0): the tables report across seeds.
base: dqn.yaml
seed: 2
out: runs/train/dqn_seed2
