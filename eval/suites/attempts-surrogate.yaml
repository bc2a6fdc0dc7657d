# The shipped dqn against dqn-surrogate (attempt 9, gamma 0.95, trained on PTZSurrogate-v0; seeds 0-2, pooled
# as 'dqn-surrogate (3 seeds)') on the attempts suite's scenes, paired by episode (results/ANALYSIS.md,
# "Training on the surrogate") and the dqn-gamma095 seeds (the same gamma trained on PTZ-v0, seeds 0-2, pooled as
# 'dqn-gamma095 (3 seeds)'). Every episode runs on PTZ-v0,
# the rendered world with the real detectors.
name: attempts-surrogate
description: dqn against the surrogate-trained dqn-surrogate seeds and servo/oracle on the attempts suite's scenes; R_total and success per scene
table: attempts
detectors: [yolov8n-onnx]
policies: [dqn, 'dqn-surrogate*', 'dqn-gamma095*']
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
