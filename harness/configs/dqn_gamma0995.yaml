# The paper's gamma 0.995 (dqn.yaml before attempt 9 settled gamma 0.95), with dqn.yaml's
# budget, seed, scenes and settings otherwise: what attempt 9 compares the shipped dqn against.
base: dqn.yaml
gamma: 0.995
out: runs/train/dqn_gamma0995
