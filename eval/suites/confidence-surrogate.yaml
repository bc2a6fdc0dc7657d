# Table 1's far-road scenes (the confidence suite) for the shipped dqn and the surrogate-trained dqn-surrogate
# seeds (attempt 9; results/ANALYSIS.md, "Training on the surrogate") and the dqn-gamma095 seeds (attempt 9 trained on PTZ-v0),
# every shipped detector, on PTZ-v0.
name: confidence-surrogate
description: Table 1's far-road scenes; each detector alone vs detector + dqn or the dqn-surrogate seeds
table: table1
detectors: [yolov8n-onnx, ssdlite-onnx, frcnn-onnx]
policies: [dqn, 'dqn-surrogate*', 'dqn-gamma095*']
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
