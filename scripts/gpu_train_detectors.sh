#!/usr/bin/env bash
# Detector training on a machine with an NVIDIA GPU (the device tool lends one for a few
# minutes): what takes hours on 2 CPU cores. Renders the data set the shipped detectors were
# fine-tuned on (v5) if it is not there, trains YOLOX-nano from scratch on CUDA and leaves its
# weights, ONNX file and card in detectors/weights/ (copy them back and commit).
# YOLO=1 also fine-tunes YOLOv8n from the shipped weights into runs/detectors-gpu (not shipped:
# YOLOv8n is the in-loop detector, so shipping new weights makes every learned policy stale).
# Run from the repository root after `source scripts/setup.sh`; EPOCHS_YOLOX / EPOCHS_YOLO set the lengths.
set -euo pipefail
export XDG_RUNTIME_DIR="${XDG_RUNTIME_DIR:-/tmp/xdg-runtime}"
mkdir -p "$XDG_RUNTIME_DIR"
nvidia-smi --query-gpu=name,memory.total --format=csv
DATA=runs/datasets/v5
[ -f "$DATA/dataset.json" ] || harness detectors dataset --out "$DATA" --train 2000 --val 300 --seed 5 \
  --background 0.25 --decoy-beside 0.25
harness detectors train yolox-nano --data "$DATA" --epochs "${EPOCHS_YOLOX:-60}" --batch 64 --seed 0 --device cuda
if [ "${YOLO:-0}" = 1 ]; then
  harness detectors train yolov8n --data "$DATA" --epochs "${EPOCHS_YOLO:-30}" --batch 32 --seed 0 --device cuda \
    --init detectors/weights/yolov8n.pt --score-target binary --out runs/detectors-gpu --no-install
fi
harness detectors curves
