# The shipped dqn against the variants tried to make it beat servo (results/ANALYSIS.md,
# "Attempts"): each variant is its own config and policy, evaluated on the same episodes.
# Patterns expand to whichever variants are shipped. dqn-literal is the paper's hyperparameters
# read literally (the shipped dqn before attempt 6); dqn-search is attempt 7 (PTZSearch-v0:
# the extended observation plus the pan and tilt turned since the start); dqn-far is attempt 8 (the far
# road drawn three times as often), dqn-mix attempt 10 (half the training scenes drawn as the confidence
# suite draws its scenes). Attempt 9 made gamma 0.95 dqn's own: dqn-gamma0995 keeps the paper's 0.995,
# which the attempts before it trained with. dqn-rthres075 and
# dqn-extended (attempts 2 and 4) trained against the YOLOv8n weights before decoys v2 and are
# left out until retrained; their results are in results/ANALYSIS.md.
name: attempts
description: dqn against its variants (the paper read literally, an evaluation epsilon, an exploration schedule) and servo/oracle; R_total and success per scene
table: attempts
detectors: [yolov8n-onnx]
policies: [dqn, 'dqn@eps=0.05', 'dqn-literal', 'dqn-explore*', 'dqn-search*', 'dqn-search@eps=0.05', 'dqn-far*', 'dqn-gamma*', 'dqn-mix*']
primary_policy: dqn
baselines: [servo, oracle]
cells:
  - {name: far, scenario: {route: far}, distribution: {hours: [8.0, 17.0], weathers: [clear, overcast]}}
  - {name: medium, scenario: {route: medium}, distribution: {hours: [8.0, 17.0], weathers: [clear, overcast]}}
  - {name: near, scenario: {route: near}, distribution: {hours: [8.0, 17.0], weathers: [clear, overcast]}}
  - {name: drive, scenario: {route: drive}, distribution: {hours: [8.0, 17.0], weathers: [clear, overcast]}, cycle: {speed_levels: [1, 2, 3, 4, 5, 6, 7]}}
  - {name: night, distribution: {routes: [near, medium, far], hours: [20.0, 28.0], weathers: [clear]}}
  - {name: fog or snow, distribution: {routes: [near, medium, far], hours: [8.0, 17.0]}, cycle: {weathers: [fog, snow]}}
  - {name: target lost, distribution: {routes: [near, medium], hours: [8.0, 17.0], weathers: [clear, overcast]}, aim: away}
episodes: {quick: 8, paper: 30}
baseline_episodes: {quick: 3, paper: 30}
seed: 900
