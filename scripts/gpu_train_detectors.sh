#!/usr/bin/env bash
# Detector training on a machine with an NVIDIA GPU (the device tool lends one for a few
# minutes): what takes hours on 2 CPU cores. Renders the World v2 data set if it is not
# there, trains YOLOX-nano from scratch and fine-tunes YOLOv8n from the shipped weights,
# all on CUDA, and leaves the weights, ONNX files and cards in detectors/weights/ (copy
# them back and commit). Run from the repository root after `source scripts/setup.sh`;
# EPOCHS_YOLOX / EPOCHS_YOLO set the lengths.
set -euo pipefail
export XDG_RUNTIME_DIR="${XDG_RUNTIME_DIR:-/tmp/xdg-runtime}"
mkdir -p "$XDG_RUNTIME_DIR"
nvidia-smi --query-gpu=name,memory.total --format=csv
DATA=runs/datasets/v2
[ -f "$DATA/dataset.json" ] || harness detectors dataset --out "$DATA" --train 2000 --val 300 --seed 0 --background 0.15
harness detectors train yolox-nano --data "$DATA" --epochs "${EPOCHS_YOLOX:-60}" --batch 64 --seed 0 --device cuda
harness detectors train yolov8n --data "$DATA" --epochs "${EPOCHS_YOLO:-30}" --batch 32 --seed 0 --device cuda \
  --init detectors/weights/yolov8n.pt --score-target peak --out runs/detectors-gpu
harness detectors curves
