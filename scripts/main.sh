#!/usr/bin/env bash
# The project's main job: set up (idempotent), then the quick paper run.
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
source "$ROOT/scripts/setup.sh"
cd "$ROOT"
harness doctor
harness scenes preview --out results/preview.png
