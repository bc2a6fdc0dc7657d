"""Validation of a detector on a rendered data set.

mAP@0.5 comes from torchmetrics' ``MeanAveragePrecision`` (pycocotools
backend). The confidence-against-pixel-height curve is the property the
whole method rests on: small, far vehicles get low confidence, zoomed and
centred ones high confidence.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np

from .base import DECOY, VEHICLE, Detections, Detector

__all__ = ["ValSample", "load_split", "evaluate", "validation_summary", "SUMMARY_BINS", "confidence_by_height", "plot_confidence_curves", "plot_shipped_curves", "save_figure", "HEIGHT_BINS"]

#: pixel-height bins of the confidence curve
HEIGHT_BINS = (0, 6, 10, 16, 24, 32, 48, 64, 96, 1000)


@dataclass
class ValSample:
    image: np.ndarray  # RGB uint8
    boxes: np.ndarray  # (N, 4) xyxy
    labels: np.ndarray  # (N,) class ids


def load_split(dataset: Path | str, split: str = "val", limit: int | None = None) -> list[ValSample]:
    """Images and ground truth of one split, from its COCO json."""
    root = Path(dataset)
    coco = json.loads((root / f"coco_{split}.json").read_text())
    by_image: dict[int, list] = {}
    for a in coco["annotations"]:
        by_image.setdefault(a["image_id"], []).append(a)
    out = []
    for im in coco["images"][:limit]:
        anns = by_image.get(im["id"], [])
        img = cv2.imread(str(root / im["file_name"]))[..., ::-1].copy()
        boxes = np.array([[x, y, x + w, y + h] for x, y, w, h in (a["bbox"] for a in anns)], np.float32).reshape(-1, 4)
        out.append(ValSample(img, boxes, np.array([a["category_id"] for a in anns], np.int64)))
    return out


def _iou(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    x0 = np.maximum(a[:, None, 0], b[None, :, 0])
    y0 = np.maximum(a[:, None, 1], b[None, :, 1])
    x1 = np.minimum(a[:, None, 2], b[None, :, 2])
    y1 = np.minimum(a[:, None, 3], b[None, :, 3])
    inter = np.clip(x1 - x0, 0, None) * np.clip(y1 - y0, 0, None)
    area = lambda z: (z[:, 2] - z[:, 0]) * (z[:, 3] - z[:, 1])  # noqa: E731
    return inter / (area(a)[:, None] + area(b)[None, :] - inter + 1e-9)


def evaluate(detector: Detector, samples: list[ValSample], batch: int = 8) -> dict:
    """mAP@0.5 per class (torchmetrics) and per-object matched confidences.

    :returns: ``{"map50": .., "map50_vehicle": .., "map50_decoy": .., "matches": [(class, height, vehicle_conf), ...],
        "surest_vehicle": [score per sample]}`` where ``vehicle_conf`` is the best ``vehicle`` score overlapping the
        object (IoU >= 0.3), 0 if none, and ``surest_vehicle`` each image's best ``vehicle`` score anywhere, 0 if none.
    """
    import torch
    from torchmetrics.detection import MeanAveragePrecision

    metric = MeanAveragePrecision(iou_type="bbox", iou_thresholds=[0.5], class_metrics=True, backend="pycocotools")
    matches, surest = [], []
    for i in range(0, len(samples), batch):
        chunk = samples[i : i + batch]
        dets: list[Detections] = detector.detect_batch([s.image for s in chunk])
        preds, targets = [], []
        for s, d in zip(chunk, dets):
            preds.append({"boxes": torch.from_numpy(d.boxes), "scores": torch.from_numpy(d.scores), "labels": torch.from_numpy(d.class_ids)})
            targets.append({"boxes": torch.from_numpy(s.boxes), "labels": torch.from_numpy(s.labels)})
            v = d.of_class(VEHICLE)
            surest.append(_surest(v))
            ious = _iou(s.boxes, v.boxes) if len(v) and len(s.boxes) else np.zeros((len(s.boxes), 0))
            for j in range(len(s.boxes)):
                ok = ious[j] >= 0.3 if ious.shape[1] else np.zeros(0, bool)
                conf = float(v.scores[ok].max()) if ok.any() else 0.0
                matches.append((int(s.labels[j]), float(s.boxes[j, 3] - s.boxes[j, 1]), conf))
        metric.update(preds, targets)
    res = metric.compute()
    per_class = dict(zip(res["classes"].tolist(), res["map_per_class"].tolist())) if res["classes"].numel() > 1 else {}
    return {
        "map50": float(res["map_50"]),
        "map50_vehicle": float(per_class.get(VEHICLE, res["map_50"])),
        "map50_decoy": float(per_class.get(DECOY, float("nan"))),
        "matches": matches,
        "surest_vehicle": surest,
    }


def _surest(d: Detections) -> float:
    return float(d.scores.max()) if len(d) else 0.0


#: the pixel heights :func:`validation_summary` reports median confidence over: far cars at zoom 1, the
#: expected size a_e (about 30 px), and a car zoomed in
SUMMARY_BINS = ((16, 24), (24, 32), (32, 48), (48, 1000))


def validation_summary(detector: Detector, samples: list[ValSample], score: float = 0.5) -> dict:
    """What a candidate is judged by before it ships, on one labelled split.

    :returns: ``{"map50_vehicle", "map50_decoy", "decoys_as_vehicle", "background_images_with_vehicle",
        "median_confidence": {"16-24 px": .., ...}, "objects": {"vehicle": n, "decoy": n, "background_images": n}}``: the share of decoys
        with a ``vehicle`` box of ``score`` or more on them, the share of images with no labelled object that get one
        (background views, and objects too small, hidden or fogged to label), and
        the median vehicle confidence on real vehicles per height bin (``None`` for an empty bin).
    """
    ev = evaluate(detector, samples)
    m = np.array([(c, h, conf) for c, h, conf in ev["matches"]], float).reshape(-1, 3)
    vehicles, decoys = m[m[:, 0] == VEHICLE], m[m[:, 0] == DECOY]
    on_empty = [conf for s, conf in zip(samples, ev["surest_vehicle"]) if len(s.boxes) == 0]
    medians = {}
    for lo, hi in SUMMARY_BINS:
        sel = vehicles[(vehicles[:, 1] >= lo) & (vehicles[:, 1] < hi), 2]
        medians[f"{lo}-{hi} px" if hi < 1000 else f"{lo}+ px"] = round(float(np.median(sel)), 3) if len(sel) else None
    return {
        "map50_vehicle": round(ev["map50_vehicle"], 4),
        "map50_decoy": round(ev["map50_decoy"], 4),
        "decoys_as_vehicle": round(float((decoys[:, 2] >= score).mean()), 3) if len(decoys) else None,
        "background_images_with_vehicle": round(sum(c >= score for c in on_empty) / len(on_empty), 3) if on_empty else None,
        "median_confidence": medians,
        "objects": {"vehicle": len(vehicles), "decoy": len(decoys), "background_images": len(on_empty)},
    }


def confidence_by_height(matches: list, class_id: int = VEHICLE) -> list[dict]:
    """Mean and median vehicle confidence per pixel-height bin (``None`` for a bin with no box: valid JSON, unlike NaN)."""
    arr = np.array([(m[1], m[2]) for m in matches if m[0] == class_id], float).reshape(-1, 2)  # (class, height, conf, ...)
    rows = []
    for lo, hi in zip(HEIGHT_BINS[:-1], HEIGHT_BINS[1:]):
        sel = arr[(arr[:, 0] >= lo) & (arr[:, 0] < hi), 1]
        rows.append({"lo": lo, "hi": hi, "n": int(len(sel)), "mean": float(sel.mean()) if len(sel) else None,
                     "median": float(np.median(sel)) if len(sel) else None})
    return rows


def plot_confidence_curves(curves: dict[str, list[dict]], out: Path | str, title: str = "") -> Path:
    """One line per detector: mean vehicle confidence against box height."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6.4, 4.0), dpi=110)
    for name, rows in curves.items():
        xs = [np.sqrt(r["lo"] * r["hi"]) if r["lo"] else r["hi"] / 2 for r in rows if r["n"]]
        ys = [r["mean"] for r in rows if r["n"]]
        ax.plot(xs, ys, marker="o", label=name)
    ax.set_xscale("log")
    ticks = [8, 16, 32, 64, 128, 256]  # plain numbers: matplotlib's minor log labels overlap here
    ax.set_xticks(ticks, [str(t) for t in ticks])
    ax.minorticks_off()
    ax.set_xlabel("vehicle box height (pixels, log scale)")
    ax.set_ylabel("mean 'vehicle' confidence")
    ax.set_ylim(0, 1.02)
    ax.grid(alpha=0.3)
    ax.legend()
    ax.set_title(title or "Detector confidence rises with target size (held-out rendered scenes)")
    return save_figure(fig, out)


def save_figure(fig, out: Path | str) -> Path:
    """Lay out, write (creating the folder) and close a matplotlib figure."""
    import matplotlib.pyplot as plt

    fig.tight_layout()
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out)
    plt.close(fig)
    return out


def plot_shipped_curves(weights_dir: Path | str, out: Path | str | None = None) -> Path:
    """Every shipped detector's confidence-against-height curve (from its card) in one plot.

    :param weights_dir: folder holding the ``NAME.json`` cards written by training.
    :param out: PNG to write; default ``WEIGHTS_DIR/confidence_vs_height.png``.
    """
    import json

    weights_dir = Path(weights_dir)
    curves = {}
    for card_path in sorted(weights_dir.glob("*.json")):
        card = json.loads(card_path.read_text())
        if "confidence_by_height" in card:
            curves[card["name"]] = card["confidence_by_height"]
    if not curves:
        raise ValueError(f"no detector cards with a confidence curve in {weights_dir}")
    return plot_confidence_curves(curves, out or weights_dir / "confidence_vs_height.png",
                                  title="Shipped detectors: confidence rises with target size (validation scenes)")
