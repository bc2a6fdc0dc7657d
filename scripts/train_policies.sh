#!/usr/bin/env bash
# Train and ship the default DQN policy and its three ablations (Table 4), all
# four in parallel with one CPU thread each. Their commands and seeds end up in
# harness/shipped_policies/NAME/card.json. Takes about an hour on 2 CPU cores.
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
source "$ROOT/scripts/setup.sh"
cd "$ROOT"
export LP_NUM_THREADS=1 OMP_NUM_THREADS=1
mkdir -p runs/train
for name in dqn dqn_no_rthres dqn_no_rpos dqn_no_rcon; do
  harness train -c "harness/configs/$name.yaml" "detector_kwargs={threads: 1}" --ship "$name" > "runs/train/$name.log" 2>&1 &
done
wait
