"""Inference speed of every shipped detector: PyTorch against ONNX Runtime, on 2 CPU threads."""

from __future__ import annotations

import time

import numpy as np

from .registry import WEIGHTS_DIR, list_detectors, make_detector

__all__ = ["benchmark"]


def benchmark(frames: int = 30, width: int = 320, height: int = 240, threads: int = 2) -> list[tuple[str, float]]:
    """ms per frame for each registered detector whose weights are shipped."""
    import torch

    torch.set_num_threads(threads)
    rng = np.random.default_rng(0)
    frame = rng.integers(0, 255, (height, width, 3), dtype=np.uint8)
    rows = []
    for name, entry in list_detectors().items():
        w = entry.kwargs.get("weights")
        if not w or not (WEIGHTS_DIR / w).is_file():
            continue
        kwargs = {"threads": threads} if "onnx" in entry.factory else {}
        det = make_detector(name, **kwargs)
        for _ in range(3):
            det.detect(frame)
        t = time.perf_counter()
        for _ in range(frames):
            det.detect(frame)
        rows.append((f"{name} ({'ONNX Runtime' if 'onnx' in entry.factory else 'PyTorch'}) {width}x{height}", (time.perf_counter() - t) / frames * 1000))
    return rows
