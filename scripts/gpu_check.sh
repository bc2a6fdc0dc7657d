#!/usr/bin/env bash
# One short check on a machine with an NVIDIA GPU (the device tool): does SAPIEN render on it,
# do the detectors run on CUDA, and what does one env step cost there? Prints the figures the
# README's performance table takes. Run from the repository root after scripts/setup.sh.
set -euo pipefail
export XDG_RUNTIME_DIR="${XDG_RUNTIME_DIR:-/tmp/xdg-runtime}"
mkdir -p "$XDG_RUNTIME_DIR"
nvidia-smi --query-gpu=name,driver_version,memory.total --format=csv || true
harness doctor
harness scenes bench --frames 40
harness bench env --profile --steps 300
