# A tiny end-to-end run for CI: one near target, short episodes.
name: smoke
description: CI smoke test of the whole pipeline
table: smoke
detectors: [yolov8n-onnx]
policies: [dqn]
baselines: [static, servo]
cells:
  - {name: near, scenario: {route: near, hour: 12.0}, distribution: {weathers: [clear]}}
episodes: {quick: 1, paper: 1}
max_steps: 30
seed: 7
