"""YOLOX-nano training through ``pixeltable-yolox`` (the maintained fork of Megvii's YOLOX).

The package's own trainer needs CUDA, so this is its training recipe in a
short loop that runs on the CPU too: its model (``YoloxNano``'s depth and
width, two classes), its COCO data set with mosaic and HSV/flip
augmentation (``MosaicDetection``, ``TrainTransform``), its parameter groups,
warm-up cosine schedule and EMA, and its L1 box loss in the last,
mosaic-free epochs. Trained from scratch on the project's rendered data set:
nothing is downloaded.

YOLOX trains each assigned anchor's class score towards the IoU of its
predicted box (``cls_target = one_hot * IoU`` in ``YoloxHead.get_losses``),
and scores a box as objectness times class score: like YOLOv8's task-aligned
targets, that levels the score off near the IoU the model reaches, however
sure it is of the car. ``score_target="binary"`` trains the class score of
every anchor SimOTA assigns towards 1 instead (the same assignment, the IoU
factor dropped), as ``yolov8n``'s option of that name does.

The exported ONNX model takes what :class:`detectors.onnx.OnnxDetector` feeds
every model (RGB in 0-1, letterboxed) and converts it to the BGR 0-255 input
YOLOX is trained on; its ``(1, N, 5 + C)`` output is decoded there.
"""

from __future__ import annotations

import json
import math
import time
from pathlib import Path

import numpy as np
from tqdm import tqdm

__all__ = ["train_yolox", "export_yolox_onnx", "build_yolox", "binary_class_targets", "SCORE_TARGETS"]

#: the YOLOX variant trained here (YOLOX's smallest, near YOLOv8n's cost at 320 px)
VARIANT = "yolox_nano"
#: what each assigned anchor's class score is trained towards: its box's IoU (YOLOX's own) or 1
SCORE_TARGETS = ("iou", "binary")


def build_yolox(num_classes: int = 2):
    """The YOLOX-nano module (``pixeltable-yolox``), freshly initialised, and its config."""
    from yolox.config import YoloxConfig

    exp = YoloxConfig.get_named_config(VARIANT)
    exp.num_classes = num_classes
    return exp.get_model(), exp


def binary_class_targets(head) -> None:
    """Make ``head`` train each assigned anchor's class score towards 1, not towards its IoU.

    ``get_assignments`` (SimOTA) returns the IoU of each matched prediction, which ``get_losses``
    uses only to scale the one-hot class target; it is replaced by ones, so the assignment, the box,
    objectness and L1 losses are YOLOX's own.
    """
    import torch

    assign = head.get_assignments

    def get_assignments(*args, **kwargs):
        classes, fg_mask, ious, matched, num_fg = assign(*args, **kwargs)
        return classes, fg_mask, torch.ones_like(ious), matched, num_fg

    head.get_assignments = get_assignments


def _rgb01_to_bgr255(model):
    import torch

    class Wrapped(torch.nn.Module):
        def __init__(self, inner):
            super().__init__()
            self.inner = inner

        def forward(self, x):
            return self.inner(x[:, [2, 1, 0]] * 255.0)

    return Wrapped(model)


def export_yolox_onnx(weights: Path, out: Path, hw: tuple[int, int] = (256, 320)) -> Path:
    """Export the trained state dict at the env's frame shape (240 rows letterboxed to 256)."""
    import torch

    model, _ = build_yolox()
    model.load_state_dict(torch.load(weights, map_location="cpu", weights_only=True))
    model.eval()
    model.head.decode_in_inference = True
    torch.onnx.export(_rgb01_to_bgr255(model), torch.zeros(1, 3, *hw), str(out), input_names=["images"],
                      output_names=["output"], opset_version=17, dynamo=False)
    return out


def _loader(data: Path, exp, size: int, batch: int, mosaic: bool, seed: int):
    import torch
    from yolox.data import CocoDataset, MosaicDetection, TrainTransform

    base = CocoDataset(data_dir=str(data.resolve()), json_file=str((data / "coco_train.json").resolve()), name="",
                       img_size=(size, size), preproc=TrainTransform(max_labels=50, flip_prob=exp.flip_prob, hsv_prob=exp.hsv_prob))
    ds = MosaicDetection(base, img_size=(size, size), mosaic=mosaic,
                         preproc=TrainTransform(max_labels=120, flip_prob=exp.flip_prob, hsv_prob=exp.hsv_prob),
                         degrees=exp.degrees, translate=exp.translate, mosaic_scale=exp.mosaic_scale,
                         mixup_scale=exp.mixup_scale, shear=exp.shear, enable_mixup=exp.enable_mixup,
                         mosaic_prob=exp.mosaic_prob, mixup_prob=exp.mixup_prob)
    g = torch.Generator().manual_seed(seed)
    return torch.utils.data.DataLoader(ds, batch_size=batch, shuffle=True, num_workers=2, generator=g, drop_last=True,
                                       persistent_workers=False)


def train_yolox(cfg, data: Path, run_dir: Path) -> tuple[Path, Path]:
    """Train (or resume, or fine-tune from ``cfg.init``) and export; returns the state dict and ONNX paths."""
    import torch
    from yolox.utils import LRScheduler, ModelEMA

    torch.manual_seed(cfg.seed)
    np.random.seed(cfg.seed)
    model, exp = build_yolox()
    if cfg.init:
        model.load_state_dict(torch.load(cfg.init, map_location="cpu", weights_only=True))
    if cfg.score_target == "binary":
        binary_class_targets(model.head)
    device = torch.device(cfg.device)
    model.to(device)
    if cfg.lr:  # --lr is YOLOX's learning rate for a batch of 64, as its configs give it
        exp.basic_lr_per_img = cfg.lr / 64
    opt = exp.get_optimizer(cfg.batch)
    ema = ModelEMA(model, 0.9998)
    ckpt_path = run_dir / "last.pt"
    start = 0
    if cfg.resume and ckpt_path.is_file():
        ck = torch.load(ckpt_path, map_location=device, weights_only=False)
        model.load_state_dict(ck["model"])
        ema.ema.load_state_dict(ck["ema"])
        ema.updates = ck["ema_updates"]
        opt.load_state_dict(ck["optimizer"])
        start = ck["epoch"] + 1
    no_aug = max(1, math.ceil(cfg.epochs * 0.15))  # YOLOX's last 15 of 300 epochs, scaled
    size = max(32, cfg.imgsz // 32 * 32)
    iters = None
    log = run_dir / "train_log.jsonl"
    for epoch in range(start, cfg.epochs):
        last_phase = epoch >= cfg.epochs - no_aug
        loader = _loader(data, exp, size, cfg.batch, mosaic=not last_phase, seed=cfg.seed + epoch)
        if iters is None:
            iters = len(loader)
            sched = LRScheduler(exp.scheduler, exp.basic_lr_per_img * cfg.batch, iters, cfg.epochs,
                                warmup_epochs=0 if cfg.init else min(exp.warmup_epochs, max(1, cfg.epochs // 10)),
                                warmup_lr_start=exp.warmup_lr, no_aug_epochs=no_aug, min_lr_ratio=exp.min_lr_ratio)
        model.head.use_l1 = last_phase
        model.train()
        t0, total = time.time(), 0.0
        bar = tqdm(loader, desc=f"yolox epoch {epoch + 1}/{cfg.epochs}", unit="batch")
        for i, (imgs, targets, _, _) in enumerate(bar):
            lr = sched.update_lr(epoch * iters + i + 1)
            for group in opt.param_groups:
                group["lr"] = lr
            out = model(imgs.float().to(device), targets.float().to(device))
            opt.zero_grad()
            out["total_loss"].backward()
            opt.step()
            ema.update(model)
            total += float(out["total_loss"].detach())
            bar.set_postfix(loss=f"{total / (i + 1):.3f}", lr=f"{lr:.2e}", refresh=False)
        torch.save({"model": model.state_dict(), "ema": ema.ema.state_dict(), "ema_updates": ema.updates,
                    "optimizer": opt.state_dict(), "epoch": epoch}, ckpt_path.with_suffix(".tmp"))
        ckpt_path.with_suffix(".tmp").replace(ckpt_path)
        with log.open("a") as f:
            f.write(json.dumps({"epoch": epoch + 1, "loss": total / max(iters, 1), "seconds": round(time.time() - t0, 1)}) + "\n")
    weights = run_dir / "yolox-nano.pt"
    torch.save({k: v.cpu() for k, v in ema.ema.state_dict().items()}, weights)
    return weights, export_yolox_onnx(weights, run_dir / "yolox-nano.onnx")
