"""YOLOv8 through ultralytics (AGPL-3.0), run offline."""

from __future__ import annotations

import os
import shutil
from pathlib import Path

import numpy as np

from .base import Detections, Detector, DetectorError, resolve_device

__all__ = ["YoloDetector", "ultralytics_offline", "check_weights"]


def ultralytics_offline() -> None:
    """Keep ultralytics from reaching the network or the user's home folder."""
    root = Path(__file__).resolve().parent.parent
    os.environ.setdefault("YOLO_OFFLINE", "1")
    os.environ.setdefault("YOLO_CONFIG_DIR", str(root / ".cache" / "ultralytics"))
    cfg_dir = Path(os.environ["YOLO_CONFIG_DIR"])
    cfg_dir.mkdir(parents=True, exist_ok=True)
    # ultralytics fetches Arial.ttf for plot labels unless it finds one here: give it a local font
    import matplotlib

    dejavu = Path(matplotlib.get_data_path()) / "fonts" / "ttf" / "DejaVuSans.ttf"
    for name in ("Arial.ttf", "Arial.Unicode.ttf"):
        if not (cfg_dir / name).exists() and dejavu.is_file():
            shutil.copyfile(dejavu, cfg_dir / name)


def check_weights(path: Path | str | None) -> Path:
    """A weights path that exists and is not empty, or a clear error."""
    if path is None:
        raise DetectorError("this detector needs weights=PATH")
    p = Path(path)
    if not p.is_file():
        if p.suffix == ".onnx" and p.with_suffix(".pt").is_file():
            hint = f"export it from {p.with_suffix('.pt').name} with `harness detectors export {p.stem}`"
        else:
            hint = "train it with `harness detectors train`, or pass weights=PATH"
        raise DetectorError(f"weights file not found: {p} ({hint})")
    if p.stat().st_size < 1024:
        raise DetectorError(f"weights file {p} is too small to be a model ({p.stat().st_size} bytes): corrupt or a placeholder")
    return p


class YoloDetector(Detector):
    """An ultralytics YOLO model.

    :param weights: a ``.pt`` checkpoint written by ``harness detectors train yolov8n``.
    :param imgsz: inference size (the long side).
    """

    def __init__(self, weights: Path | str, imgsz: int = 320, conf: float = 0.05, device: str = "auto"):
        super().__init__(conf, resolve_device(device, "torch"))
        ultralytics_offline()
        from ultralytics import YOLO

        path = check_weights(weights)
        self.imgsz = imgsz
        try:
            self.model = YOLO(str(path), task="detect")
            # ultralytics loads some formats lazily: one tiny prediction surfaces a bad file now
            self.model.predict(np.zeros((64, 64, 3), np.uint8), imgsz=imgsz, device=self.device, verbose=False)
        except Exception as e:  # noqa: BLE001 - any load failure means a bad file
            raise DetectorError(f"could not load YOLO weights {path}: {e}") from e

    def _detect_batch(self, frames: list[np.ndarray]) -> list[Detections]:
        # ultralytics expects BGR numpy images
        results = self.model.predict(
            [f[..., ::-1] for f in frames], imgsz=self.imgsz, conf=self.conf, device=self.device, verbose=False
        )
        out = []
        for r in results:
            b = r.boxes
            out.append(Detections(b.xyxy.cpu().numpy(), b.conf.cpu().numpy(), b.cls.cpu().numpy().astype(np.int64)))
        return out
