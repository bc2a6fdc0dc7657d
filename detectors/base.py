"""One detection format and one detector interface for every adapter."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Sequence

import numpy as np

from scenes.errors import UserError

__all__ = ["CLASS_NAMES", "VEHICLE", "DECOY", "Detections", "Detector", "DetectorError", "check_frame", "resolve_device"]

#: Class ids shared by every detector, data set and label file.
CLASS_NAMES = ("vehicle", "decoy")
VEHICLE, DECOY = 0, 1


class DetectorError(UserError, RuntimeError):
    """A user-fixable detector problem: unknown name, missing or corrupt weights, bad frame."""


@dataclass
class Detections:
    """Detections in one frame: boxes xyxy in pixels, scores, class ids and names."""

    boxes: np.ndarray = field(default_factory=lambda: np.zeros((0, 4), np.float32))
    scores: np.ndarray = field(default_factory=lambda: np.zeros(0, np.float32))
    class_ids: np.ndarray = field(default_factory=lambda: np.zeros(0, np.int64))

    def __post_init__(self):
        self.boxes = np.asarray(self.boxes, np.float32).reshape(-1, 4)
        self.scores = np.asarray(self.scores, np.float32).reshape(-1)
        self.class_ids = np.asarray(self.class_ids, np.int64).reshape(-1)
        if not len(self.boxes) == len(self.scores) == len(self.class_ids):
            raise ValueError("boxes, scores and class_ids must have the same length")

    def __len__(self) -> int:
        return len(self.scores)

    @property
    def class_names(self) -> list[str]:
        return [CLASS_NAMES[i] for i in self.class_ids]

    def of_class(self, class_id: int) -> "Detections":
        keep = self.class_ids == class_id
        return Detections(self.boxes[keep], self.scores[keep], self.class_ids[keep])

    def best(self, class_id: int = VEHICLE) -> tuple[np.ndarray, float] | None:
        """The highest-scoring box of a class and its score, or None."""
        keep = np.nonzero(self.class_ids == class_id)[0]
        if len(keep) == 0:
            return None
        i = keep[np.argmax(self.scores[keep])]
        return self.boxes[i], float(self.scores[i])

    def to_dict(self) -> dict:
        return {
            "boxes": self.boxes.round(2).tolist(),
            "scores": self.scores.round(4).tolist(),
            "class_ids": self.class_ids.tolist(),
            "class_names": self.class_names,
        }


def check_frame(frame: np.ndarray) -> np.ndarray:
    """Reject anything but an RGB uint8 (H, W, 3) frame, with a clear message."""
    if not isinstance(frame, np.ndarray):
        raise DetectorError(f"frame must be a numpy array, got {type(frame).__name__}")
    if frame.dtype != np.uint8:
        raise DetectorError(f"frame must be uint8 RGB, got dtype {frame.dtype}")
    if frame.ndim != 3 or frame.shape[2] != 3 or frame.shape[0] < 8 or frame.shape[1] < 8:
        raise DetectorError(f"frame must have shape (H, W, 3), got {frame.shape}")
    return frame


def resolve_device(device: str, backend: str = "torch") -> str:
    """``"auto"`` becomes ``"cuda"`` where the backend sees an NVIDIA GPU, else ``"cpu"``; other values pass.

    :param backend: ``"torch"`` (PyTorch models) or ``"onnx"`` (ONNX Runtime's CUDA provider).
    """
    if device != "auto":
        return device
    if backend == "onnx":
        import onnxruntime as ort

        return "cuda" if "CUDAExecutionProvider" in ort.get_available_providers() else "cpu"
    import torch

    return "cuda" if torch.cuda.is_available() else "cpu"


class Detector:
    """Detect vehicles and decoys in RGB uint8 frames.

    Subclasses implement :meth:`_detect_batch`; :meth:`detect` and
    :meth:`detect_batch` validate frames first.

    :param conf: drop detections scoring below this.
    :param device: ``"cpu"``, ``"cuda"`` or ``"auto"`` (CUDA where present; see :func:`resolve_device`).
    """

    name = "detector"

    def __init__(self, conf: float = 0.05, device: str = "cpu"):
        self.conf = conf
        self.device = device

    def detect(self, frame: np.ndarray) -> Detections:
        return self.detect_batch([frame])[0]

    def detect_batch(self, frames: Sequence[np.ndarray]) -> list[Detections]:
        return self._detect_batch([check_frame(f) for f in frames])

    def _detect_batch(self, frames: list[np.ndarray]) -> list[Detections]:
        raise NotImplementedError
