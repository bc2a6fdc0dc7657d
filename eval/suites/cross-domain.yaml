# Train in daylight, test at night, in fog and in snow (as the DAT benchmark does).
name: cross-domain
description: The daylight-only policy (dqn-day, once shipped) and the all-conditions one by day, at night, in fog and in snow (DAT protocol)
table: cross-domain
detectors: [yolov8n-onnx]
policies: ['dqn-day*', dqn]  # the daylight-only policy (once shipped) beside the all-conditions one
cells:
  - {name: day, distribution: {routes: [medium, far], hours: [9.0, 16.0], weathers: [clear]}}
  - {name: night, distribution: {routes: [near, medium], hours: [21.0, 23.5], weathers: [clear]}}
  - {name: fog, distribution: {routes: [near, medium], hours: [9.0, 16.0], weathers: [fog]}}
  - {name: snow, distribution: {routes: [medium, far], hours: [9.0, 16.0], weathers: [snow]}}
episodes: {quick: 2, paper: 30}
baseline_episodes: {quick: 1, paper: 30}
seed: 600
