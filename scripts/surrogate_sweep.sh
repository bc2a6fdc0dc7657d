#!/usr/bin/env bash
# Train training configs on PTZSurrogate-v0 (the world's geometry and YOLOv8n's measured response:
# harness/surrogate.py) at their full budget, a few minutes each on 2 CPU cores, then play each greedily
# on the surrogate: on the confidence suite's scenes (the far road by day) and on the training scenes.
# A diagnostic of the training setups, not a result: the policies are written to runs/surrogate/NAME
# (SURROGATE_RUNS=DIR for another folder; a policy already there is played, not trained again).
#   scripts/surrogate_sweep.sh [NAME ...]     (default: dqn dqn_gamma0995 dqn_mix dqn_literal)
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
source "$ROOT/scripts/setup.sh"
cd "$ROOT"
export LP_NUM_THREADS=1 OMP_NUM_THREADS=1
names=("$@")
[ ${#names[@]} -gt 0 ] || names=(dqn dqn_gamma0995 dqn_mix dqn_literal)
policies=()
runs="${SURROGATE_RUNS:-runs/surrogate}"
for name in "${names[@]}"; do
  cfg="harness/configs/$name.yaml"
  [ -f "$cfg" ] || { echo "no config $cfg" >&2; exit 2; }
  out="$runs/$name"
  if [ ! -f "$out/policy.zip" ]; then
    echo "[surrogate] training $name (log: $out.log)"
    mkdir -p "$runs"
    harness train -c "$cfg" env_id=PTZSurrogate-v0 eval_every=0 "out=$out" > "$out.log" 2>&1
  fi
  policies+=("dqn:$out/policy.zip")
done
harness surrogate-eval oracle servo static "${policies[@]}" --suite confidence --episodes 50
harness surrogate-eval oracle servo static "${policies[@]}" --config harness/configs/dqn.yaml --episodes 50
