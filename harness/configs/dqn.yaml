# The shipped default policy: the paper's DQN hyperparameters and step budget
# (harness/train.py defaults: 158,720 steps), on every condition the suites test:
# any hour (day, dusk, night), every weather preset, every route and speed level,
# and a decoy in a quarter of the scenes. Two worker processes share the 2 cores.
#
# What the paper leaves open, settled here (results/ANALYSIS.md, attempts 5 and 6):
# - epsilon falls linearly from 1.0 to the paper's 0.1 over the first tenth of training
#   (SB3's schedule; the paper gives epsilon 0.1 and no schedule);
# - one gradient step per transition (train_freq 1 and gradient_steps 2 with two envs),
#   about 158,720 updates; the target network is synced every 100 steps, i.e. every
#   100 updates. The paper does not say how often the network is trained; SB3's default
#   (train_freq 4, gradient_steps 1) gave one update per 8 transitions with two envs, and
#   a policy that stopped improving at 15,000 steps (dqn_literal.yaml).
# - the greedy policy is evaluated every 10,000 steps (5 episodes; eval/ in the run).
# - gamma 0.95 instead of the paper's 0.995 (attempt 9, decided on 3 seeds): with 0.995 taking
#   the right action one step later costs about 0.5% of the value, so at a far, centred car
#   the actions differ by under 1% of Q and which one wins is noise; with 0.95 the same delay
#   costs about 5%, and the horizon (about 20 actions) still spans the 20-action success
#   streak. The paper's value is kept as dqn_gamma0995.yaml.
total_timesteps: 158720
seed: 0
n_envs: 2
gamma: 0.95
detector: yolov8n-onnx
detector_kwargs: {threads: 1}
scenarios:
  hours: [0.0, 24.0]
  weathers: [clear, overcast, fog, rain, snow]
  routes: [near, medium, far, drive]
  speed_levels: [1, 2, 3, 4, 5, 6, 7]
  decoy_prob: 0.25
  aim_offset_frac: 0.8
exploration_initial_eps: 1.0
exploration_fraction: 0.1
train_freq: 1
gradient_steps: 2
checkpoint_every: 10000
eval_every: 10000
out: runs/train/dqn
