# Seed 1 of the full model (dqn.yaml, which is seed 0): the tables report across seeds.
base: dqn.yaml
seed: 1
out: runs/train/dqn_seed1
