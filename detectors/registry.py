"""Detector registry: names mapped to lazily imported factories.

Importing this module loads no deep-learning framework: each entry names
its factory as ``"module:attr"`` and is imported on first use. An unknown
name fails with the known names and a "did you mean".

Users bring their own detector with :func:`register` (any callable that
returns a :class:`detectors.base.Detector`), or an ONNX file through the
``onnx`` entry: ``make_detector("onnx", weights="my_yolox.onnx")``.
"""

from __future__ import annotations

import difflib
import importlib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from .base import DetectorError

__all__ = ["WEIGHTS_DIR", "DetectorEntry", "register", "make_detector", "list_detectors", "get_entry", "DEFAULT_DETECTOR",
           "versioned_weights", "detector_version"]

WEIGHTS_DIR = Path(__file__).resolve().parent / "weights"
#: The detector the env runs in the loop unless told otherwise.
DEFAULT_DETECTOR = "yolov8n-onnx"


@dataclass
class DetectorEntry:
    """How to build one registered detector.

    :param factory: ``"module:callable"`` imported on first use.
    :param kwargs: keyword arguments for the factory (weights paths are relative to ``WEIGHTS_DIR``).
    :param description: one line for ``harness detectors list``.
    :param version_of: the weights file whose fingerprint is this entry's version, where its own
        weights are derived from it on each machine (``frcnn.onnx`` is exported from the committed
        ``frcnn.pt`` at set-up, and an export is not the same bytes twice): results made on
        different machines with the same trained weights then carry the same version.
    """

    factory: str
    kwargs: dict[str, Any] = field(default_factory=dict)
    description: str = ""
    version_of: str | None = None


_REGISTRY: dict[str, DetectorEntry] = {
    "yolov8n": DetectorEntry(
        "detectors.yolo:YoloDetector", {"weights": "yolov8n.pt"}, "YOLOv8n (ultralytics, PyTorch), trained on rendered scenes"
    ),
    "yolov8n-onnx": DetectorEntry(
        "detectors.onnx:OnnxDetector", {"weights": "yolov8n.onnx"}, "YOLOv8n exported to ONNX, run by ONNX Runtime (default)"
    ),
    "ssdlite": DetectorEntry(
        "detectors.torchvision_models:TorchvisionDetector",
        {"arch": "ssdlite", "weights": "ssdlite.pt"},
        "SSDlite320 MobileNetV3 (torchvision), trained on rendered scenes",
    ),
    "ssdlite-onnx": DetectorEntry(
        "detectors.onnx:OnnxDetector", {"weights": "ssdlite.onnx"}, "SSDlite exported to ONNX, run by ONNX Runtime"
    ),
    "frcnn": DetectorEntry(
        "detectors.torchvision_models:TorchvisionDetector",
        {"arch": "frcnn", "weights": "frcnn.pt"},
        "Faster R-CNN MobileNetV3-FPN (torchvision), two-stage; stands in for Cascade R-CNN",
    ),
    "frcnn-onnx": DetectorEntry(
        "detectors.onnx:OnnxDetector", {"weights": "frcnn.onnx"}, "Faster R-CNN exported to ONNX, run by ONNX Runtime",
        version_of="frcnn.pt",  # frcnn.onnx (76 MB) is not committed: scripts/setup.sh exports it
    ),
    "yolox-nano-onnx": DetectorEntry(
        "detectors.onnx:OnnxDetector", {"weights": "yolox-nano.onnx"},
        "YOLOX-nano (pixeltable-yolox), trained on rendered scenes, run by ONNX Runtime",
    ),
    "onnx": DetectorEntry(
        "detectors.onnx:OnnxDetector", {}, "any YOLOv8/YOLOX-style or torchvision-style ONNX model: pass weights=PATH"
    ),
}


def register(name: str, factory: str, description: str = "", **kwargs: Any) -> None:
    """Add or replace a registry entry (``factory`` is ``"module:callable"``)."""
    _REGISTRY[name] = DetectorEntry(factory, kwargs, description)


def list_detectors() -> dict[str, DetectorEntry]:
    return dict(_REGISTRY)


def get_entry(name: str) -> DetectorEntry:
    if name not in _REGISTRY:
        close = difflib.get_close_matches(name, _REGISTRY, n=1)
        hint = f" (did you mean {close[0]!r}?)" if close else ""
        raise DetectorError(f"unknown detector {name!r}{hint}; known: {', '.join(_REGISTRY)}")
    return _REGISTRY[name]


def _weights_path(weights: Any) -> Path:
    """An entry's ``weights``: absolute, or an existing relative path, or else a file in :data:`WEIGHTS_DIR`."""
    w = Path(weights)
    return w if w.is_absolute() or w.exists() else WEIGHTS_DIR / w


def weights_fingerprint(path: Path | str) -> str:
    """First 12 hex digits of the SHA-256 of a weights file; ``""`` if there is no such file."""
    import hashlib

    path = Path(path)
    return hashlib.sha256(path.read_bytes()).hexdigest()[:12] if path.is_file() else ""


def versioned_weights(name: str) -> str | None:
    """The weights file a registered detector is versioned by (``version_of``, else its own weights); ``None`` if none."""
    entry = get_entry(name)
    return entry.version_of or entry.kwargs.get("weights")


def detector_version(name: str) -> str:
    """A registered detector's weights fingerprint (first 12 hex digits of the SHA-256 of its weights file).

    ``""`` for an entry without a weights file. Results carry it, so a resumed run re-runs the
    episodes of a detector retrained since. An entry with ``version_of`` takes that file's fingerprint.
    """
    weights = versioned_weights(name)
    if weights is None:
        return ""
    return weights_fingerprint(_weights_path(weights))


def make_detector(name: str, **overrides: Any):
    """Build a registered detector; ``overrides`` replace the entry's keyword arguments.

    :param name: a registry name, see :func:`list_detectors`.
    """
    entry = get_entry(name)
    kwargs = {**entry.kwargs, **overrides}
    if "weights" in kwargs and kwargs["weights"] is not None:
        kwargs["weights"] = _weights_path(kwargs["weights"])
    module_name, attr = entry.factory.split(":")
    factory = getattr(importlib.import_module(module_name), attr)
    det = factory(**kwargs)
    det.name = name
    return det
