# Attempt 10 (results/ANALYSIS.md): dqn.yaml with half of the training scenes drawn as the
# confidence suite draws its scenes (far road, by day, clear/overcast/rain, aim offset 0.5, no
# decoy; its own draws, not the suite's scenes) and the other half as dqn's. Against the data:
# over the shipped dqn's last 20,000 training steps that kind of scene was 3% of the steps and
# fog 37% (harness training-scenes). If this does not zoom in on the far road either, the
# failure is in the learning, not in what the replay buffer holds.
# Same budget, seed and settings as dqn otherwise.
# Based on dqn_gamma0995.yaml (the paper's gamma 0.995, what dqn.yaml had when this was trained).
base: dqn_gamma0995.yaml
scenarios:
  mix:
    - {prob: 0.5, routes: [far], hours: [7.0, 18.0], weathers: [clear, overcast, rain], aim_offset_frac: 0.5, decoy_prob: 0.0}
out: runs/train/dqn_mix
