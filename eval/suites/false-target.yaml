# Table 3 and Figure 8: the camera starts on a decoy at the far end (the oracle inspects it by its
# ground-truth box: the upper bound of judging it); the real
# vehicle is parked out of view. Judged false: in the last 20 steps no
# 'vehicle' detection of 0.5 or more overlaps the decoy, which is still in view.
name: false-target
description: Two kinds of decoy at the far end; judged false or not, and when (Table 3, Figure 8)
table: table3
detectors: [yolov8n-onnx]
policies: [dqn, 'dqn-seed*']
cells:
  - name: cutout
    scenario: {route: medium, along_m: 120.0, decoys: [{kind: cutout, route: far, along_m: 0.0}]}
    distribution: {hours: [9.0, 16.0], weathers: [clear]}
    aim: decoy
  - name: block
    scenario: {route: medium, along_m: 120.0, decoys: [{kind: block, route: far, along_m: 0.0}]}
    distribution: {hours: [9.0, 16.0], weathers: [clear]}
    aim: decoy
episodes: {quick: 2, paper: 30}
baseline_episodes: {quick: 1, paper: 30}
policy_episodes: {'dqn-seed*': {quick: 0, paper: 30}}  # further seeds: paper scale only
max_steps: 120
seed: 400
