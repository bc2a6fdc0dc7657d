# Ablation (paper Table 4): dqn.yaml trained without one COMPRF component
# (use_pos: false), for the same number of steps as the full model.
base: dqn.yaml
reward: {use_pos: false}
out: runs/train/dqn_no_rpos
