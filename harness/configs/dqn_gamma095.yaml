# Attempt 9 (results/ANALYSIS.md): dqn.yaml with gamma 0.95 instead of the paper's 0.995,
# against the retrained dqn's flat Q-function. With gamma 0.995 taking the right action one
# step later costs about 0.5% of the value, so at a far, centred car the shipped dqn's actions
# differ by under 1% of Q and which one wins is noise; with 0.95 the same delay costs about 5%,
# and the horizon (about 20 actions) still spans the 20-action success streak.
# Same budget, seed, scenes and settings as dqn otherwise.
base: dqn.yaml
gamma: 0.95
out: runs/train/dqn_gamma095
