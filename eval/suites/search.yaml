# Attempt 13 (results/ANALYSIS.md, "A search built in"): the shipped dqn alone against the same weights with a
# built-in pan sweep while nothing is detected (dqn@sweep=18: harness.policies.PanSweep takes over after 4
# observations in a row with nothing detected), with servo/oracle, on the scenes where nothing may be detected
# for a while: the target aimed past (Table 4's target lost), night, and fog or snow. The cells and the seed are
# the attempts suite's, so its episodes are the same scenes. Where the target stays detected the two play alike.
# servo@sweep=18 is servo with the same sweep: what the sweep does for any controller, not only the learned one.
name: search
description: dqn alone against dqn with a built-in pan sweep while nothing is detected (dqn@sweep=18) and servo with the same sweep, with servo/oracle, where the target starts out of view, at night and in fog or snow; R_total and success per scene
table: attempts
detectors: [yolov8n-onnx]
policies: [dqn, 'dqn@sweep=18', 'servo@sweep=18']
primary_policy: dqn
baselines: [servo, oracle]
cells:
  - {name: target lost, distribution: {routes: [near, medium], hours: [8.0, 17.0], weathers: [clear, overcast]}, aim: away}
  - {name: night, distribution: {routes: [near, medium, far], hours: [20.0, 28.0], weathers: [clear]}}
  - {name: fog or snow, distribution: {routes: [near, medium, far], hours: [8.0, 17.0]}, cycle: {weathers: [fog, snow]}}
episodes: {quick: 12, paper: 30}
baseline_episodes: {quick: 4, paper: 30}
seed: 900
