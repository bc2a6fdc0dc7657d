#!/usr/bin/env bash
# Copy a policy training's latest checkpoint (model and replay buffer, about 1 MB), its monitor
# files and TensorBoard scalars into harness/train_checkpoints/NAME, to commit, so that
# scripts/train_policies.sh resumes it on another machine. Usage: scripts/stash_training.sh NAME
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$ROOT"
name="${1:?usage: scripts/stash_training.sh NAME}"
run="runs/train/$name"
latest="$(ls "$run"/checkpoints/dqn_*_steps.zip 2>/dev/null | sed -E 's/.*dqn_([0-9]+)_steps.zip/\1/' | sort -n | tail -1)"
[ -n "$latest" ] || { echo "no checkpoint in $run/checkpoints" >&2; exit 2; }
stash="harness/train_checkpoints/$name"
rm -rf "$stash"
mkdir -p "$stash/checkpoints"
cp "$run/checkpoints/dqn_${latest}_steps.zip" "$run/checkpoints/dqn_replay_buffer_${latest}_steps.pkl" "$stash/checkpoints/"
for folder in monitor tb; do [ -d "$run/$folder" ] && cp -r "$run/$folder" "$stash/"; done
[ -f "$run/training.json" ] && cp "$run/training.json" "$stash/"
du -sh "$stash"
echo "stashed $name at step $latest: commit $stash"
