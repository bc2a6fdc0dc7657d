# Attempt 9 on the attempts suite's scenes, paired by episode (results/ANALYSIS.md, "Training on the
# surrogate" and "Attempt 9"): the paper's gamma 0.995 (dqn-gamma0995, the comparison every difference is
# taken against) beside the shipped dqn at gamma 0.95 (seeds 0-2, pooled as 'dqn (3 seeds)') and the same
# gamma trained on PTZSurrogate-v0 (dqn-surrogate, seeds 0-2, pooled as 'dqn-surrogate (3 seeds)').
# Every episode runs on PTZ-v0, the rendered world with the real detectors.
name: attempts-surrogate
description: gamma 0.995 (dqn-gamma0995) against the shipped dqn seeds (gamma 0.95) and the surrogate-trained dqn-surrogate seeds, with servo/oracle, on the attempts suite's scenes; R_total and success per scene
table: attempts
detectors: [yolov8n-onnx]
policies: [dqn-gamma0995, dqn, 'dqn-seed*', 'dqn-surrogate*']
primary_policy: dqn-gamma0995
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
