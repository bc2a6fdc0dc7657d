total_timesteps: 158720
learning_rate: 0.001
buffer_size: 20000
batch_size: 256
gamma: 0.95
target_update_interval: 100
exploration_eps: 0.1
exploration_initial_eps: 1.0
exploration_fraction: 0.1
exploration_repeat: null
learning_starts: 1000
train_freq: 1
gradient_steps: 2
net_arch:
- 64
- 64
seed: 0
n_envs: 2
detector: yolov8n-onnx
detector_kwargs:
  threads: 1
env_id: PTZ-v0
env_kwargs: {}
reward: {}
scenarios:
  hours:
  - 7.0
  - 18.0
  weathers:
  - clear
  - overcast
  - rain
  routes:
  - near
  - medium
  - far
  - drive
  speed_levels:
  - 1
  - 2
  - 3
  - 4
  - 5
  - 6
  - 7
  decoy_prob: 0.25
  aim_offset_frac: 0.8
give_up_after: null
checkpoint_every: 10000
eval_every: 10000
eval_episodes: 5
out: runs/train/dqn_day
