#!/usr/bin/env bash
# Train and ship the policies the suites name, one after another, each at the paper's
# budget (158,720 steps, two worker processes; about 75 min each on 2 CPU cores):
#   dqn dqn_seed1 dqn_seed2 dqn_no_rthres dqn_no_rpos dqn_no_rcon dqn_day
# or the names given as arguments. Resumable across machines:
#   - a policy already shipped at its config's full budget is skipped;
#   - a run with checkpoints in runs/train/NAME resumes from the latest;
#   - otherwise a stash committed in harness/train_checkpoints/NAME (scripts/stash_training.sh)
#     is restored first and resumed; the stash is deleted once the policy ships.
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
source "$ROOT/scripts/setup.sh"
cd "$ROOT"
export LP_NUM_THREADS=1 OMP_NUM_THREADS=1
mkdir -p runs/train
names=("$@")
[ ${#names[@]} -gt 0 ] || names=(dqn dqn_seed1 dqn_seed2 dqn_no_rthres dqn_no_rpos dqn_no_rcon dqn_day)
for name in "${names[@]}"; do
  cfg="harness/configs/$name.yaml"
  [ -f "$cfg" ] || { echo "no config $cfg" >&2; exit 2; }
  if python - "$cfg" "harness/shipped_policies/$name/card.json" <<'PY'
import json, sys
from pathlib import Path
from harness.train import load_config
card = Path(sys.argv[2])
sys.exit(0 if card.is_file() and json.loads(card.read_text())["num_timesteps"] >= load_config(sys.argv[1]).total_timesteps else 1)
PY
  then
    echo "[train] $name: shipped at its full budget, skipped"
    continue
  fi
  run="runs/train/$name"
  stash="harness/train_checkpoints/$name"
  if ! ls "$run"/checkpoints/dqn_*_steps.zip >/dev/null 2>&1 && [ -d "$stash" ]; then
    echo "[train] $name: restoring the committed stash $stash"
    mkdir -p "$run"
    cp -r "$stash"/. "$run"/
  fi
  resume=()
  ls "$run"/checkpoints/dqn_*_steps.zip >/dev/null 2>&1 && resume=(--resume)
  echo "[train] $name ${resume[*]:-} (log: $run.log)"
  harness train -c "$cfg" "${resume[@]}" --ship "$name" >> "$run.log" 2>&1
  rm -rf "$stash"
done
