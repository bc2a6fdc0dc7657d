# Attempt 5 (results/ANALYSIS.md): dqn.yaml with epsilon falling linearly from 1.0 to
# the paper's 0.1 over the first tenth of training (15,872 steps) instead of 0.1 from
# the start. No training so far (attempts 1, 2 and 4) found value in `zoom_in`: with
# epsilon 0.1 from step 0 the policy settles on `stay` early, and the two or three
# centred zoom-ins a far target needs are rarely drawn at random. The greedy policy is
# evaluated every 10,000 steps (5 episodes drawn from the training scenes; eval/mean_reward
# in the TensorBoard scalars), since the epsilon-0.1 training curve did not rank the
# greedy policies. Same budget, seed and scenes as dqn; evaluated, like every policy,
# under PTZ-v0's reward.
base: dqn.yaml
exploration_initial_eps: 1.0
exploration_fraction: 0.1
eval_every: 10000
out: runs/train/dqn_explore
