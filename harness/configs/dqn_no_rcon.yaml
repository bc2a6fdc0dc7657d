# Ablation (paper Table 4): dqn.yaml trained without one COMPRF component
# (use_con: false), for the same number of steps as the full model.
base: dqn.yaml
reward: {use_con: false}
out: runs/train/dqn_no_rcon
