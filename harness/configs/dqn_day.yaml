# Cross-domain (DAT protocol): dqn.yaml's budget and hyperparameters trained on
# daylight scenes only (07:00-18:00, clear/overcast/rain), evaluated by day, at
# night, in fog and in snow beside the all-conditions policy (suite cross-domain).
base: dqn.yaml
scenarios:
  hours: [7.0, 18.0]
  weathers: [clear, overcast, rain]
out: runs/train/dqn_day
