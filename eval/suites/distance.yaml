# Table 2 (top): static targets on the far, medium and near routes.
name: distance
description: Static target on the far, medium and near routes; R_total (Table 2, distance scene)
table: table2-distance
detectors: [yolov8n-onnx]
policies: [dqn, 'dqn-seed*']
cells:
  - {name: far, scenario: {route: far}, distribution: {hours: [8.0, 17.0], weathers: [clear, overcast]}}
  - {name: medium, scenario: {route: medium}, distribution: {hours: [8.0, 17.0], weathers: [clear, overcast]}}
  - {name: near, scenario: {route: near}, distribution: {hours: [8.0, 17.0], weathers: [clear, overcast]}}
episodes: {quick: 3, paper: 30}
baseline_episodes: {quick: 1, paper: 30}
policy_episodes: {'dqn-seed*': {quick: 0, paper: 30}}  # further seeds: paper scale only
seed: 200
