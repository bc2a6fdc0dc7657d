# Table 1's far-road scenes (the confidence suite) for attempt 9 (results/ANALYSIS.md): the shipped dqn at
# gamma 0.95 (seeds 0-2, pooled as 'dqn (3 seeds)', the row the table's goal is checked on), the paper's
# gamma 0.995 (dqn-gamma0995) and the surrogate-trained dqn-surrogate seeds; every shipped detector, on PTZ-v0.
name: confidence-surrogate
description: Table 1's far-road scenes; each detector alone vs detector + the dqn seeds, dqn-gamma0995 or the dqn-surrogate seeds
table: table1
detectors: [yolov8n-onnx, ssdlite-onnx, frcnn-onnx]
policies: [dqn, 'dqn-seed*', dqn-gamma0995, 'dqn-surrogate*']
cells:
  - name: random
    distribution:
      routes: [far]
      hours: [7.0, 18.0]
      weathers: [clear, overcast, rain]
      aim_offset_frac: 0.5
episodes: {quick: 4, paper: 150}
baseline_episodes: {quick: 2, paper: 150}
seed: 100
