#!/usr/bin/env bash
# Train and ship the policies the suites name, one after another, each at the paper's
# budget (158,720 steps, two worker processes; about 2 h each on 2 CPU cores):
#   dqn dqn_seed1 dqn_seed2 dqn_no_rthres dqn_no_rpos dqn_no_rcon dqn_day
# or the names given as arguments. Resumable across machines:
#   - a policy already shipped at its config's full budget, against the shipped detector weights and
#     with its config's settings, is skipped; one trained against other weights (stale: the in-loop
#     detector was retrained) or with other settings (the config, or the one it starts from, was
#     edited since: harness.train.shipped_config_changes) is trained again;
#   - a run with checkpoints in runs/train/NAME resumes from the latest, unless they were trained
#     against other detector weights (then the run is moved to runs/train/NAME.stale and starts afresh);
#   - otherwise a stash committed in harness/train_checkpoints/NAME (scripts/stash_training.sh)
#     is restored first and resumed (not a stale one); the stash is deleted once the policy ships.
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
  run="runs/train/$name"
  stash="harness/train_checkpoints/$name"
  # what is there already: "shipped" (at the full budget, against the shipped detector), else for the run
  # folder and the stash each "current" or "stale" (checkpoints trained against other detector weights) or "none"
  read -r shipped run_state stash_state < <(python - "$cfg" "$name" "$run" "$stash" <<'PY'
import json, sys
from pathlib import Path
from detectors.registry import detector_version
from harness.policies import stale_policy
from harness.train import load_config, shipped_config_changes
cfg, name, run, stash = load_config(sys.argv[1]), sys.argv[2], Path(sys.argv[3]), Path(sys.argv[4])
now = detector_version(cfg.detector)
card = Path("harness/shipped_policies") / name / "card.json"
changes = shipped_config_changes(card.with_name("config.yaml"), cfg) if card.is_file() else []
for change in changes:
    print(f"[train] {name}: the shipped policy's config differs from {sys.argv[1]} ({change})", file=sys.stderr)
shipped = (card.is_file() and json.loads(card.read_text())["num_timesteps"] >= cfg.total_timesteps
           and stale_policy(name.replace("_", "-")) is None and not changes)
def state(folder):
    if not list((folder / "checkpoints").glob("dqn_*_steps.zip")):
        return "none"
    record = folder / "training.json"  # written as each segment ends; a run killed outright has none yet
    if not record.is_file():
        return "current"
    versions = {s.get("detector_version") for s in json.loads(record.read_text()).get("segments", [])}
    return "current" if versions <= {now} else "stale"
print("yes" if shipped else "no", state(run), state(stash))
PY
)
  if [ "$shipped" = yes ]; then
    echo "[train] $name: shipped at its full budget against the shipped detector, skipped"
    continue
  fi
  if [ "$run_state" = stale ]; then
    echo "[train] $name: $run trained against other detector weights; moved to $run.stale, starting afresh"
    rm -rf "$run.stale" && mv "$run" "$run.stale"
    run_state=none
  fi
  if [ "$stash_state" = stale ]; then
    echo "[train] $name: the stash $stash trained against other detector weights; not restored"
  elif [ "$run_state" = none ] && [ "$stash_state" = current ]; then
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
