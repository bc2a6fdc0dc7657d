# Table 2 (bottom): a vehicle driving along the medium road at 7 speed levels.
name: speed
description: Moving target at speed levels 1-7; R_total (Table 2, sports scene)
table: table2-speed
detectors: [yolov8n-onnx]
policies: [dqn, 'dqn-seed*']
cells:
  - {name: 'speed 1', scenario: {route: drive, speed_level: 1}, distribution: {hours: [8.0, 17.0], weathers: [clear, overcast]}}
  - {name: 'speed 2', scenario: {route: drive, speed_level: 2}, distribution: {hours: [8.0, 17.0], weathers: [clear, overcast]}}
  - {name: 'speed 3', scenario: {route: drive, speed_level: 3}, distribution: {hours: [8.0, 17.0], weathers: [clear, overcast]}}
  - {name: 'speed 4', scenario: {route: drive, speed_level: 4}, distribution: {hours: [8.0, 17.0], weathers: [clear, overcast]}}
  - {name: 'speed 5', scenario: {route: drive, speed_level: 5}, distribution: {hours: [8.0, 17.0], weathers: [clear, overcast]}}
  - {name: 'speed 6', scenario: {route: drive, speed_level: 6}, distribution: {hours: [8.0, 17.0], weathers: [clear, overcast]}}
  - {name: 'speed 7', scenario: {route: drive, speed_level: 7}, distribution: {hours: [8.0, 17.0], weathers: [clear, overcast]}}
episodes: {quick: 2, paper: 30}
baseline_episodes: {quick: 1, paper: 30}
policy_episodes: {'dqn-seed*': {quick: 0, paper: 30}}  # further seeds: paper scale only
seed: 300
