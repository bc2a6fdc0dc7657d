"""YOLOv8n training through ultralytics, from scratch (no downloaded weights).

Score targets: ultralytics trains each class score towards the box IoU of its
anchor (task-aligned targets), so a well-placed 40 px box levels off near 0.9
however sure the model is that it is a car. ``score_target="peak"`` keeps the
task-aligned assignment and ranking but rescales each object's targets so that
its best-aligned anchor is trained towards 1, as classification-scored
detectors (SSD, Faster R-CNN) are: the score then reads "how sure is it a
vehicle", which is what the PTZ method's reward is built on.
``score_target="binary"`` goes further: every anchor the assigner gives an
object is trained towards 1 (as a classic objectness target). Under ``peak`` an
object's best anchor aims at 1 but its neighbours, which see nearly the same
pixels, aim lower, and the scores settle between the two.
"""

from __future__ import annotations

from contextlib import nullcontext
from pathlib import Path
from unittest import mock

from .yolo import ultralytics_offline

__all__ = ["train_yolo", "export_yolo_onnx", "SCORE_TARGETS", "peak_score_assigner", "binary_score_assigner"]

def _retargeted_assigner(retarget):
    """Ultralytics' ``TaskAlignedAssigner`` with the same assignment and ``retarget(self, scores, fg, gt_idx, gt_shape)``
    for its score targets (``gt_shape``: batch size and objects per image)."""
    from ultralytics.utils.tal import TaskAlignedAssigner

    class RetargetedAssigner(TaskAlignedAssigner):
        def forward(self, pd_scores, pd_bboxes, anc_points, gt_labels, gt_bboxes, mask_gt, **extra):
            labels, bboxes, scores, fg, gt_idx = super().forward(
                pd_scores, pd_bboxes, anc_points, gt_labels, gt_bboxes, mask_gt, **extra
            )
            if gt_bboxes.shape[1] == 0:
                return labels, bboxes, scores, fg, gt_idx
            return labels, bboxes, retarget(self, scores, fg, gt_idx, gt_bboxes.shape[:2]), fg, gt_idx

    return RetargetedAssigner


def peak_score_assigner():
    """Ultralytics' ``TaskAlignedAssigner`` whose targets peak at 1 for each object's best anchor."""
    import torch

    def peak(self, scores, fg, gt_idx, gt_shape):
        per_anchor = scores.amax(-1) * fg  # one class per anchor
        best = torch.zeros(gt_shape, device=scores.device, dtype=scores.dtype)
        best = best.scatter_reduce(1, gt_idx, per_anchor, reduce="amax", include_self=True)
        scale = best.gather(1, gt_idx).clamp_(min=self.eps)
        return scores / scale.unsqueeze(-1) * fg.unsqueeze(-1)

    return _retargeted_assigner(peak)


def binary_score_assigner():
    """Ultralytics' ``TaskAlignedAssigner`` whose targets are 1 for every anchor it assigns to an object."""

    def binary(self, scores, fg, gt_idx, gt_shape):
        return (scores > 0).to(scores.dtype)  # ultralytics' targets are 0 off the assigned anchors already

    return _retargeted_assigner(binary)


#: ``--score-target`` -> the assigner class factory patched into ultralytics' loss (None: its own)
_ASSIGNERS = {"iou": None, "peak": peak_score_assigner, "binary": binary_score_assigner}
SCORE_TARGETS = tuple(_ASSIGNERS)


def export_yolo_onnx(weights: Path, hw: tuple[int, int] = (256, 320)) -> Path:
    """Export to ONNX at the env's frame shape (240 rows letterboxed to 256)."""
    ultralytics_offline()
    from ultralytics import YOLO

    out = YOLO(str(weights)).export(format="onnx", imgsz=list(hw), simplify=False, dynamic=False, opset=17, verbose=False)
    return Path(out)


def train_yolo(cfg, data: Path, run_dir: Path) -> tuple[Path, Path]:
    ultralytics_offline()
    from ultralytics import YOLO

    # the loss looks its assigner class up when it is built, at the first training batch
    assigner = _ASSIGNERS[cfg.score_target]
    patch = mock.patch("ultralytics.utils.loss.TaskAlignedAssigner", assigner()) if assigner else nullcontext()
    last = run_dir / "train" / "weights" / "last.pt"
    with patch:
        if cfg.resume and last.is_file():
            YOLO(str(last)).train(resume=True)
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
                device=0 if cfg.device == "cuda" else "cpu",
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
