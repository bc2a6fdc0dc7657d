# Table 1 and Figure 5: each detector alone (first frame, camera as placed)
# against detector + policy (mean confidence over the episode's last 20 steps).
# The far road only: there the default YOLOv8n's first frame is in the paper's
# "detector alone" band (0.73 over 20 of these scenarios, targets 16 px tall; on
# the medium road it is already 0.94 at 29 px, which leaves a policy nothing to gain).
name: confidence
description: Random target positions on the far road; each detector alone vs detector + policy (Table 1, Figure 5)
table: table1
detectors: [yolov8n-onnx, ssdlite-onnx, frcnn-onnx, yolox-nano-onnx]
policies: [dqn, 'dqn-seed*']
cells:
  - name: random
    distribution:
      routes: [far]
      hours: [7.0, 18.0]
      weathers: [clear, overcast, rain]
      aim_offset_frac: 0.5
episodes: {quick: 4, paper: 150}
baseline_episodes: {quick: 2, paper: 150}
policy_episodes: {'dqn-seed*': {quick: 0, paper: 150}}  # further seeds: paper scale only
seed: 100
