# Table 4: the full model against policies trained without r_thres, r_pos or
# r_con, by success rate (confidence > 0.9 for 20 consecutive actions).
name: ablation
description: Full COMPRF vs without r_thres / r_pos / r_con; success rate (Table 4)
table: table4
detectors: [yolov8n-onnx]
policies: [dqn, 'dqn-seed*', dqn-no-rthres, dqn-no-rpos, dqn-no-rcon]
cells:
  - {name: near, scenario: {route: near}, distribution: {hours: [8.0, 17.0], weathers: [clear, overcast]}}
  - {name: medium, scenario: {route: medium}, distribution: {hours: [8.0, 17.0], weathers: [clear, overcast]}}
  - {name: far, scenario: {route: far}, distribution: {hours: [8.0, 17.0], weathers: [clear, overcast]}}
  - {name: move, scenario: {route: drive}, distribution: {hours: [8.0, 17.0], weathers: [clear, overcast], speed_levels: [2, 3, 4]}}
  - {name: target lost, distribution: {routes: [near, medium], hours: [8.0, 17.0], weathers: [clear, overcast]}, aim: away}
episodes: {quick: 2, paper: 30}
baseline_episodes: {quick: 1, paper: 30}
policy_episodes: {'dqn-seed*': {quick: 0, paper: 30}}  # further seeds: paper scale only
seed: 500
