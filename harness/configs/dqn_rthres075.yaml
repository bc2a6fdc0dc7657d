# Attempt 2 (results/ANALYSIS.md): dqn.yaml with r_thres raised from 0.6 to 0.75.
# At 0.6 a centred far target left at zoom 1 (area a quarter of a_e or less,
# confidence 0.8) still earns about 0.67-0.74 a step, so `stay` there is worth nearly
# as much as zooming in; at 0.75 such a step earns 0, while a centred box at half of
# a_e or more with confidence 0.45 or more still clears it. Same budget and seed as dqn; evaluated,
# like every policy, under PTZ-v0's default reward (r_thres 0.6), so R_total compares.
# Based on dqn_gamma0995.yaml (the paper's gamma 0.995, what dqn.yaml had when this was trained).
base: dqn_gamma0995.yaml
reward: {r_thres: 0.75}
out: runs/train/dqn_rthres075
