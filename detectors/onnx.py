"""ONNX Runtime adapter for YOLOv8-, YOLOX- and torchvision-style detection models.

The output layout is recognised from the model's outputs:

* one output ``(1, 4 + C, N)``: YOLOv8 (``cx, cy, w, h`` then class scores);
* one output ``(1, N, 5 + C)``: YOLOX (``cx, cy, w, h, objectness`` then class scores);
* three outputs ``boxes (N, 4)``, ``scores (N,)``, ``labels (N,)``: torchvision
  detection models exported by :func:`detectors.export.export_torchvision`
  (labels count from 1, 0 is background).

Images are letterboxed to the model's input size (grey padding, like
ultralytics) and boxes mapped back to frame pixels.
"""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np

from .base import Detections, Detector, DetectorError, resolve_device
from .yolo import check_weights

__all__ = ["OnnxDetector", "letterbox"]


def letterbox(img: np.ndarray, hw: tuple[int, int]) -> tuple[np.ndarray, float, tuple[int, int]]:
    """Resize keeping aspect ratio and pad to ``hw``; returns the image, scale and (left, top) padding."""
    h, w = img.shape[:2]
    s = min(hw[0] / h, hw[1] / w)
    nh, nw = int(round(h * s)), int(round(w * s))
    if (nh, nw) != (h, w):
        img = cv2.resize(img, (nw, nh), interpolation=cv2.INTER_LINEAR)
    top, left = (hw[0] - nh) // 2, (hw[1] - nw) // 2
    out = np.full((hw[0], hw[1], 3), 114, np.uint8)
    out[top : top + nh, left : left + nw] = img
    return out, s, (left, top)


class OnnxDetector(Detector):
    """Run an exported detector with ONNX Runtime on the CPU (or CUDA where available).

    :param weights: the ``.onnx`` file.
    :param threads: intra-op threads (the env benchmark uses 2).
    :param iou: NMS IoU threshold for YOLO-style outputs.
    """

    def __init__(self, weights: Path | str | None = None, conf: float = 0.05, iou: float = 0.6, threads: int = 2, device: str = "auto"):
        super().__init__(conf, resolve_device(device, "onnx"))
        import onnxruntime as ort

        path = check_weights(weights)
        opts = ort.SessionOptions()
        opts.intra_op_num_threads = threads
        opts.inter_op_num_threads = 1
        # no busy-waiting between inferences: in the env loop the renderer needs those cores
        opts.add_session_config_entry("session.intra_op.allow_spinning", "0")
        opts.log_severity_level = 4  # failures raise; the log line would only repeat them on stderr
        providers = ["CUDAExecutionProvider", "CPUExecutionProvider"] if self.device == "cuda" else ["CPUExecutionProvider"]
        try:
            self.session = ort.InferenceSession(str(path), opts, providers=providers)
        except Exception as e:  # noqa: BLE001
            raise DetectorError(f"could not load ONNX model {path}: {e}") from e
        inp = self.session.get_inputs()[0]
        self.input_name = inp.name
        shape = inp.shape
        if not (isinstance(shape[2], int) and isinstance(shape[3], int)):
            raise DetectorError(f"{path}: the ONNX input needs a fixed height and width, got {shape}")
        self.hw = (shape[2], shape[3])
        outs = self.session.get_outputs()
        if len(outs) >= 3:
            self.layout = "torchvision"
        elif len(outs) == 1 and len(outs[0].shape) == 3:
            a, b = outs[0].shape[1], outs[0].shape[2]
            self.layout = "yolov8" if isinstance(a, int) and (not isinstance(b, int) or a < b) else "yolox"
        else:
            raise DetectorError(f"{path}: unrecognised output layout {[o.shape for o in outs]}")
        self.iou = iou

    def _detect_batch(self, frames: list[np.ndarray]) -> list[Detections]:
        return [self._detect_one(f) for f in frames]

    def _detect_one(self, frame: np.ndarray) -> Detections:
        img, s, (left, top) = letterbox(frame, self.hw)
        x = (img.astype(np.float32) / 255.0).transpose(2, 0, 1)[None]
        try:
            outs = self.session.run(None, {self.input_name: x})
        except Exception as e:  # noqa: BLE001 - narrowed just below
            if self.layout == "torchvision" and "requested shape:{0,-1}" in str(e):
                # A two-stage graph whose RPN kept no proposal reshapes an empty tensor to
                # (0, -1), which ONNX Runtime rejects: PyTorch returns no detections there.
                return Detections()
            raise
        if self.layout == "torchvision":
            boxes, scores, labels = outs[0], outs[1], outs[2]
            keep = scores >= self.conf
            boxes, scores, cls = boxes[keep], scores[keep], labels[keep].astype(np.int64) - 1
        else:
            p = outs[0][0]
            if self.layout == "yolov8":
                p = p.T  # (N, 4 + C)
                cls_scores = p[:, 4:]
            else:
                cls_scores = p[:, 5:] * p[:, 4:5]
            cls = cls_scores.argmax(1)
            scores = cls_scores[np.arange(len(cls)), cls]
            keep = scores >= self.conf
            p, cls, scores = p[keep], cls[keep], scores[keep]
            cx, cy, w, h = p[:, 0], p[:, 1], p[:, 2], p[:, 3]
            boxes = np.stack([cx - w / 2, cy - h / 2, cx + w / 2, cy + h / 2], 1)
            if len(boxes):
                idx = cv2.dnn.NMSBoxesBatched(
                    np.stack([boxes[:, 0], boxes[:, 1], w, h], 1).tolist(), scores.tolist(), cls.tolist(), self.conf, self.iou
                )
                idx = np.asarray(idx, np.int64).reshape(-1)
                boxes, scores, cls = boxes[idx], scores[idx], cls[idx]
        boxes = boxes.copy()
        boxes[:, [0, 2]] = np.clip((boxes[:, [0, 2]] - left) / s, 0, frame.shape[1])
        boxes[:, [1, 3]] = np.clip((boxes[:, [1, 3]] - top) / s, 0, frame.shape[0])
        order = np.argsort(-scores)
        return Detections(boxes[order], scores[order], cls[order])
