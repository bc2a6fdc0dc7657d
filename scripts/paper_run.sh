#!/usr/bin/env bash
# The paper-scale run: every suite of `paper` at 30 episodes per cell (150 scenarios in
# `confidence`), learned policies and baselines alike, into results/paper/. It takes
# several hours on 2 CPU cores, so it resumes: the per-episode results in
# results/paper/results.jsonl are committed, and a second call runs only what is missing
# (and again the episodes of any policy or detector retrained since). Episode logs are kept for the
# first episode of each cell, policy and detector (results/paper/episodes/, not committed).
# Stale policies (trained against other detector weights) are left for a call after their retraining.
# The tables and figures are refreshed in results/paper itself (--tables), beside the committed results.
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
source "$ROOT/scripts/setup.sh"
cd "$ROOT"
harness run paper --scale paper --workers "${PTZ_WORKERS:-2}" --log-sample 1 --out results/paper --tables results/paper --resume --skip-stale
