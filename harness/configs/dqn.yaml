# The shipped default policy: the paper's DQN hyperparameters and step budget
# (harness/train.py defaults: 158,720 steps), on every condition the suites test:
# any hour (day, dusk, night), every weather preset, every route and speed level,
# and a decoy in a quarter of the scenes. Two worker processes share the 2 cores.
total_timesteps: 158720
seed: 0
n_envs: 2
detector: yolov8n-onnx
detector_kwargs: {threads: 1}
scenarios:
  hours: [0.0, 24.0]
  weathers: [clear, overcast, fog, rain, snow]
  routes: [near, medium, far, drive]
  speed_levels: [1, 2, 3, 4, 5, 6, 7]
  decoy_prob: 0.25
  aim_offset_frac: 0.8
checkpoint_every: 10000
eval_every: 0
out: runs/train/dqn
