# Attempt 9 trained on PTZSurrogate-v0 (harness/surrogate.py): dqn.yaml (gamma 0.95) on the world's geometry
# and YOLOv8n 69a143b34941's measured response (detectors/weights/yolov8n-onnx.response.json) instead
# of rendered frames and the network: the paper's 158,720 steps in about 8 minutes on 2 CPU cores.
# Evaluated like every other policy, on PTZ-v0 (its observation is PTZ-v0's). On the surrogate, gamma
# 0.95 took the confidence suite's scenes from 15% success (the paper's 0.995) to 92% (results/ANALYSIS.md).
# No greedy evaluation during training: harness surrogate-eval plays it afterwards.
base: dqn.yaml
env_id: PTZSurrogate-v0
eval_every: 0
out: runs/train/dqn_surrogate
