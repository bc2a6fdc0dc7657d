"""Train registered detectors on a rendered data set and ship their weights.

``harness detectors train NAME`` runs here: training with progress and
checkpoints under ``runs/detectors/NAME``, validation mAP@0.5 with
torchmetrics, a confidence-against-height plot, ONNX export, and a card
(``detectors/weights/NAME.json``) recording the command, seed, data-set
size, time taken and the validation figures beside the shipped weights.
A run trained with ``install=False`` is a candidate, shipped later by
:mod:`detectors.ship` (``harness detectors ship``) with what was measured on it.
"""

from __future__ import annotations

import json
import platform
import sys
import time
from dataclasses import asdict, dataclass, replace
from pathlib import Path

from .base import DetectorError
from .registry import WEIGHTS_DIR

__all__ = ["TrainConfig", "train_detector", "lineage", "TRAINABLE"]

TRAINABLE = ("yolov8n", "ssdlite", "frcnn", "yolox-nano")


@dataclass
class TrainConfig:
    """One detector training run."""

    name: str = "yolov8n"
    """what to train: yolov8n, ssdlite, frcnn or yolox-nano"""
    data: str = "runs/datasets/synth"
    """data set folder written by `harness detectors dataset`"""
    epochs: int = 10
    batch: int = 16
    imgsz: int = 320
    lr: float = 0.0
    """0 picks the model's default"""
    seed: int = 0
    out: str = "runs/detectors"
    """where checkpoints and logs go"""
    install: bool = True
    """copy the final weights into detectors/weights/ and write their card"""
    resume: bool = False
    """continue from the last checkpoint in `out`"""
    init: str = ""
    """start from these weights (fine-tuning) instead of from scratch"""
    device: str = "cpu"
    """cpu, cuda or auto (CUDA where PyTorch sees a GPU); the model is trained there, validated on the CPU"""
    score_target: str = "iou"
    """yolov8n only: "iou" (ultralytics' task-aligned targets), "peak" (each object's best anchor towards 1)
    or "binary" (every anchor assigned to an object towards 1)"""
    backbone_from: str = ""
    """frcnn only: start the MobileNetV3 backbone from these SSDlite weights (the project's own)"""
    min_negatives: int = 32
    """ssdlite only: hard negatives per image at least (torchvision takes 3 per matched anchor, so an image
    without objects taught nothing); 0 keeps torchvision's rule, which the cards before this field used"""


def _dataset_size(data: Path) -> dict:
    meta = json.loads((data / "dataset.json").read_text())
    # the whole generation config (background share, decoy and weather mix), so the data set can be rendered again
    size = {"train": meta["config"]["train"], "val": meta["config"]["val"], "seed": meta["config"]["seed"],
            "background_prob": meta["config"].get("background_prob"), "command": meta.get("command"),
            "config": meta["config"], "counts": meta["counts"]}
    if "sources" in meta:  # a merged set: how to render each of its sources again
        size["sources"] = [{"command": s.get("command"), "config": s["config"]} for s in meta["sources"]]
    return size


def train_detector(cfg: TrainConfig, command: str | None = None) -> dict:
    """Train, validate, export and (optionally) install one detector; returns its card."""
    if cfg.name not in TRAINABLE:
        raise DetectorError(f"cannot train {cfg.name!r}; trainable: {', '.join(TRAINABLE)}")
    if cfg.backbone_from and cfg.name != "frcnn":
        raise DetectorError("--backbone-from applies to frcnn only (it takes SSDlite's MobileNetV3 backbone)")
    if cfg.name != "ssdlite":
        cfg = replace(cfg, min_negatives=0)  # the floor is an SSD loss term; the card records what applied
    if cfg.min_negatives < 0:
        raise DetectorError(f"--min-negatives must be 0 or more, not {cfg.min_negatives}")
    if cfg.score_target != "iou" and cfg.name not in ("yolov8n", "yolox-nano"):
        raise DetectorError("--score-target applies to yolov8n and yolox-nano only (the torchvision models score classes directly)")
    if cfg.name == "yolox-nano":
        from .yolox_train import SCORE_TARGETS
    else:
        from .yolo_train import SCORE_TARGETS
    if cfg.score_target not in SCORE_TARGETS:
        raise DetectorError(f"--score-target for {cfg.name} must be one of {', '.join(SCORE_TARGETS)}, not {cfg.score_target!r}")
    if cfg.device not in ("cpu", "cuda", "auto"):
        raise DetectorError(f"--device must be cpu, cuda or auto, not {cfg.device!r}")
    from .base import resolve_device

    device = resolve_device(cfg.device, "torch")
    if device == "cuda":
        import torch

        if not torch.cuda.is_available():
            raise DetectorError("--device cuda: PyTorch sees no CUDA GPU here (torch.cuda.is_available() is False)")
    cfg = replace(cfg, device=device)
    data = Path(cfg.data)
    if not (data / "dataset.json").is_file():
        raise DetectorError(f"no data set at {data}: render one with `harness detectors dataset --out {data}`")
    run_dir = Path(cfg.out) / cfg.name
    run_dir.mkdir(parents=True, exist_ok=True)
    t0 = time.time()
    if cfg.name == "yolov8n":
        from .yolo_train import train_yolo

        weights, onnx_path = train_yolo(cfg, data, run_dir)
    elif cfg.name == "yolox-nano":
        from .yolox_train import train_yolox

        weights, onnx_path = train_yolox(cfg, data, run_dir)
    else:
        from .torchvision_models import export_torchvision_onnx, save_compact, train_torchvision

        # shipped compact (a quarter of the file); validated and exported from exactly those weights
        weights = save_compact(train_torchvision(cfg, data, run_dir), run_dir / f"{cfg.name}-compact.pt")
        onnx_path = export_torchvision_onnx(cfg.name, weights, run_dir / f"{cfg.name}.onnx")
    train_s = time.time() - t0

    from .evaluate import confidence_by_height, evaluate, load_split, plot_confidence_curves
    from .registry import make_detector

    samples = load_split(data, "val")
    # YOLOX ships as ONNX only (its PyTorch module is needed for training, not in the loop)
    det = make_detector("onnx", weights=onnx_path) if cfg.name == "yolox-nano" else make_detector(cfg.name, weights=weights)
    ev = evaluate(det, samples)
    curve = confidence_by_height(ev["matches"])
    plot = plot_confidence_curves({cfg.name: curve}, run_dir / "confidence_vs_height.png")
    parent = None
    if cfg.init:
        # a shipped model's card sits beside its weights (NAME.json); a candidate's is its run's card.json
        cards = [Path(cfg.init).with_suffix(".json"), Path(cfg.init).parent / "card.json"]
        parent_card = next((p for p in cards if p.is_file()), None)
        parent = json.loads(parent_card.read_text()) if parent_card else {"weights": cfg.init}
    card = {
        "name": cfg.name,
        "fine_tuned_from": lineage(parent),
        "backbone_from": cfg.backbone_from or None,
        "weights_dtype": "float32" if cfg.name in ("yolov8n", "yolox-nano") else "int8 matrices (per-row scale), float16 rest",
        "command": command or " ".join(sys.argv),
        "config": asdict(cfg),
        "dataset": _dataset_size(data),
        "train_seconds": round(train_s, 1),
        "machine": f"{platform.machine()} {platform.processor() or ''}".strip(),
        "val_map50": round(ev["map50"], 4),
        "val_map50_vehicle": round(ev["map50_vehicle"], 4),
        "val_map50_decoy": round(ev["map50_decoy"], 4),
        "confidence_by_height": curve,
        # so that `harness detectors ship` finds what to copy, relative to the run folder
        "files": {"weights": _relative(weights, run_dir), "onnx": _relative(onnx_path, run_dir)},
    }
    (run_dir / "card.json").write_text(json.dumps(card, indent=2))
    if cfg.install:
        from .ship import RunFiles, install

        run = RunFiles(card, Path(weights), Path(onnx_path), Path(plot))
        install(cfg.name, run, card | {"version": run.version, "installed": f"by {card['command']}"}, WEIGHTS_DIR)
    return card


# what a card keeps of each ancestor: enough to retrace and compare, not its measurements
_ANCESTOR_FIELDS = ("name", "version", "weights", "command", "train_seconds", "val_map50", "val_map50_vehicle",
                    "val_map50_decoy", "installed")


def lineage(parent: dict | list[dict] | None) -> list[dict]:
    """The models a card's weights descend from, parent first, each as a short summary.

    A flat list keeps a card readable after many fine-tuning generations; an
    older card that nests its parent's whole card (``fine_tuned_from`` a dict)
    is read the same way.

    :param parent: the parent's card (or ``{"weights": path}`` when it has none), or a list already flat;
        None for a model trained from scratch.
    :return: one summary per ancestor (its data set as the command that made it), nearest first.
    """
    def cards(entry) -> list[dict]:  # a nested card, a flat list or nothing
        return [entry] if isinstance(entry, dict) else list(entry or [])

    chain, queue = [], cards(parent)
    while queue:
        card = queue.pop(0)
        summary = {k: card[k] for k in _ANCESTOR_FIELDS if k in card}
        if "dataset" in card:
            data = card["dataset"]
            summary["dataset"] = data["command"] if isinstance(data, dict) and "command" in data else data
        chain.append(summary)
        queue = cards(card.get("fine_tuned_from")) + queue
    return chain


def _relative(path: Path | str, root: Path) -> str:
    path = Path(path)
    return str(path.relative_to(root)) if path.is_relative_to(root) else str(path.resolve())
