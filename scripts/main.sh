#!/usr/bin/env bash
# The project's main job: set up (idempotent), then the quick paper run on the
# shipped detectors and policies. Tables, figures and episode logs land in
# runs/paper-quick/ (a second run resumes it and only rewrites the tables).
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
source "$ROOT/scripts/setup.sh"
cd "$ROOT"
harness doctor
harness scenes preview --out runs/preview.jpg
harness run paper --scale quick --workers "${PTZ_WORKERS:-2}" --out runs/paper-quick --resume
