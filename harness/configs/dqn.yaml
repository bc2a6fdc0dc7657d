# The shipped default policy: the paper's DQN hyperparameters (harness/train.py
# defaults) with a step budget this project's 2-core CPU machines allow.
# Trained in daylight, so the cross-domain suite tests it at night, in fog and in snow.
total_timesteps: 15000
seed: 0
detector: yolov8n-onnx
scenarios:
  hours: [7.0, 18.0]
  weathers: [clear, overcast, rain]
  routes: [near, medium, far, drive]
  aim_offset_frac: 0.8
checkpoint_every: 2500
eval_every: 0
out: runs/train/dqn
