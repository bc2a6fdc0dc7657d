# Ablation (paper Table 4): as dqn.yaml, trained without one COMPRF component
# (use_con: false), for the same number of steps as the full model.
total_timesteps: 15000
seed: 0
detector: yolov8n-onnx
reward: {use_con: false}
scenarios:
  hours: [7.0, 18.0]
  weathers: [clear, overcast, rain]
  routes: [near, medium, far, drive]
  aim_offset_frac: 0.8
checkpoint_every: 2500
eval_every: 0
out: runs/train/dqn_no_rcon
