"""YOLOv8n training through ultralytics, from scratch (no downloaded weights)."""

from __future__ import annotations

from pathlib import Path

from .yolo import ultralytics_offline

__all__ = ["train_yolo", "export_yolo_onnx"]


def export_yolo_onnx(weights: Path, hw: tuple[int, int] = (256, 320)) -> Path:
    """Export to ONNX at the env's frame shape (240 rows letterboxed to 256)."""
    ultralytics_offline()
    from ultralytics import YOLO

    out = YOLO(str(weights)).export(format="onnx", imgsz=list(hw), simplify=False, dynamic=False, opset=17, verbose=False)
    return Path(out)


def train_yolo(cfg, data: Path, run_dir: Path) -> tuple[Path, Path]:
    ultralytics_offline()
    from ultralytics import YOLO

    last = run_dir / "train" / "weights" / "last.pt"
    if cfg.resume and last.is_file():
        model = YOLO(str(last))
        model.train(resume=True)
    else:
        # architecture only (trained from scratch), or our own earlier weights when fine-tuning
        model = YOLO(cfg.init) if cfg.init else YOLO("yolov8n.yaml")
        model.train(
            data=str((data / "data.yaml").resolve()),
            epochs=cfg.epochs,
            batch=cfg.batch,
            imgsz=cfg.imgsz,
            seed=cfg.seed,
            deterministic=True,
            device="cpu",
            workers=2,
            pretrained=bool(cfg.init),  # False would re-initialise even a loaded checkpoint
            amp=False,
            plots=False,
            project=str(run_dir.resolve()),
            name="train",
            exist_ok=True,
            save_period=1,
            close_mosaic=max(1, cfg.epochs // 4),
            # warm-up restarts the head's bias at a high rate: on a trained model it undid
            # the first fine-tune's gains (mAP 0.88 -> 0.81 after 2 epochs)
            **({"warmup_epochs": 0.0} if cfg.init else {}),
            **({"lr0": cfg.lr} if cfg.lr else {}),
        )
    best = run_dir / "train" / "weights" / "best.pt"
    return best, export_yolo_onnx(best)
