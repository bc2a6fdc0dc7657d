"""SSDlite320 MobileNetV3 and Faster R-CNN MobileNetV3-FPN through torchvision.

Both are built without downloaded weights (``weights=None``,
``weights_backbone=None``) and trained on the rendered data set. Faster R-CNN
can start its MobileNetV3 backbone from the project's own SSDlite weights
(``backbone_from``): the two share the backbone's early and middle stages,
which makes the two-stage model trainable on CPUs in about an hour. Labels
count from 1 inside torchvision (0 is background); the adapter maps them back
to the shared class ids.
"""

from __future__ import annotations

import itertools
import json
import time
from pathlib import Path

import numpy as np

from .base import CLASS_NAMES, Detections, Detector, DetectorError, resolve_device
from .yolo import check_weights

__all__ = ["build_model", "transfer_backbone", "floor_ssd_negatives", "TorchvisionDetector", "train_torchvision",
           "export_torchvision_onnx", "read_state", "save_compact"]

ARCHS = ("ssdlite", "frcnn")


def build_model(arch: str):
    import torchvision.models.detection as D

    n = len(CLASS_NAMES) + 1
    if arch == "ssdlite":
        return D.ssdlite320_mobilenet_v3_large(weights=None, weights_backbone=None, num_classes=n, score_thresh=0.01)
    if arch == "frcnn":
        from torchvision.models.detection.anchor_utils import AnchorGenerator

        model = D.fasterrcnn_mobilenet_v3_large_fpn(
            weights=None, weights_backbone=None, num_classes=n, min_size=240, max_size=320, box_score_thresh=0.01,
            # SSDlite's input normalisation, so a backbone taken from it sees what it was trained on
            image_mean=[0.5, 0.5, 0.5], image_std=[0.5, 0.5, 0.5],
            # fewer proposals and sampled RoIs than the COCO defaults: 3.5x faster training on CPU
            # (measured ~280 ms against ~1000 ms per image) for a scene with a handful of objects
            rpn_pre_nms_top_n_train=600, rpn_post_nms_top_n_train=300, box_batch_size_per_image=128,
            rpn_pre_nms_top_n_test=300, rpn_post_nms_top_n_test=150,
        )
        # Far vehicles are 5-30 px tall and wide: smaller, flatter anchors than COCO's 32-512 px
        # squares. Same count per location (5 sizes x 3 ratios), so the RPN head is unchanged.
        model.rpn.anchor_generator = AnchorGenerator(((16, 32, 64, 128, 256),) * 3, ((0.25, 0.5, 1.0),) * 3)
        return model
    raise DetectorError(f"unknown torchvision architecture {arch!r}; known: {', '.join(ARCHS)}")


def floor_ssd_negatives(model, min_negatives: int):
    """Give every training image at least ``min_negatives`` hard negatives in an SSD's classification loss.

    torchvision's SSD keeps, per image, the ``3 x (matched anchors)`` hardest background anchors
    and drops the rest, so an image with no object adds nothing to the loss and one with a single
    far vehicle adds about three. Nothing then teaches the model that a sky, a wall or a dark frame
    is not a car: SSDlite put a 0.5+ `vehicle` box on 40% of background-only views. This keeps
    torchvision's loss and adds, for each image short of the floor, its next-hardest negatives up
    to ``min_negatives``, normalised as torchvision normalises (by the batch's matched anchors).

    :param model: a torchvision ``SSD`` (patched in place; returned).
    :param min_negatives: the floor; 0 leaves torchvision's rule alone.
    """
    import types

    import torch
    import torch.nn.functional as F
    from torchvision.models.detection.ssd import SSD

    if min_negatives <= 0:
        return model

    def compute_loss(self, targets, head_outputs, anchors, matched_idxs):
        losses = SSD.compute_loss(self, targets, head_outputs, anchors, matched_idxs)
        cls_logits = head_outputs["cls_logits"]
        cls_targets = torch.zeros(cls_logits.shape[:2], dtype=torch.int64, device=cls_logits.device)
        for i, (t, m) in enumerate(zip(targets, matched_idxs)):
            fg = m >= 0
            cls_targets[i, fg] = t["labels"][m[fg]]
        cls_loss = F.cross_entropy(cls_logits.flatten(0, 1), cls_targets.flatten(), reduction="none").view(cls_targets.shape)
        foreground = cls_targets > 0
        taken = self.neg_to_pos_ratio * foreground.sum(1, keepdim=True)  # what torchvision already counted
        rank = cls_loss.masked_fill(foreground, -float("inf")).argsort(1, descending=True).argsort(1)
        extra = (rank >= taken) & (rank < min_negatives)
        n = max(1, int(foreground.sum()))
        losses["classification"] = losses["classification"] + cls_loss[extra].sum() / n
        return losses

    model.compute_loss = types.MethodType(compute_loss, model)
    return model


def transfer_backbone(model, weights: Path | str) -> int:
    """Copy MobileNetV3 backbone tensors from a trained SSDlite into a Faster R-CNN.

    Both backbones are torchvision's ``mobilenet_v3_large`` features in the same
    order; SSDlite built without downloaded weights has a reduced tail, so the
    copy stops at the first tensor whose name or shape differs.

    :param model: a Faster R-CNN from :func:`build_model`.
    :param weights: an SSDlite state-dict file.
    :return: the number of tensors copied.
    """
    state = read_state(weights)
    src = [(k, v) for k, v in state.items() if k.startswith("backbone.features.")]
    dst = model.state_dict()
    names = [k for k in dst if k.startswith("backbone.body.")]
    copied = {}
    for (ks, v), kd in zip(src, names):
        if ks.rsplit(".", 1)[-1] != kd.rsplit(".", 1)[-1] or v.shape != dst[kd].shape:
            break
        copied[kd] = v
    if not copied:
        raise DetectorError(f"{weights} holds no MobileNetV3 backbone that fits a Faster R-CNN")
    model.load_state_dict(copied, strict=False)
    return len(copied)


def read_state(weights: Path | str) -> dict:
    """A float state dict from a checkpoint, a plain state dict or a compact file (:func:`save_compact`)."""
    import torch

    try:
        saved = torch.load(str(check_weights(weights)), map_location="cpu", weights_only=True)
        state = dict(saved.get("model", saved))
        for k, q in saved.get("int8", {}).items():
            scale = saved["int8_scale"][k].float()
            state[k] = (q.float().reshape(q.shape[0], -1) * scale[:, None]).reshape(q.shape)
        if "order" in saved:  # the model's own tensor order: transfer_backbone walks it
            state = {k: state[k] for k in saved["order"]}
    except DetectorError:
        raise
    except Exception as e:  # noqa: BLE001 - any failure means unusable weights
        raise DetectorError(f"could not load weights {weights}: {e}") from e
    return state


def _load(arch: str, weights: Path | str):
    model = build_model(arch)
    try:
        model.load_state_dict(read_state(weights))
    except DetectorError:
        raise
    except Exception as e:  # noqa: BLE001 - a state dict of another model
        raise DetectorError(f"could not load {arch} weights {weights}: {e}") from e
    return model.eval()


class TorchvisionDetector(Detector):
    """A torchvision detection model trained by ``harness detectors train``.

    :param arch: ``ssdlite`` or ``frcnn``.
    :param weights: state-dict file.
    """

    def __init__(self, arch: str, weights: Path | str, conf: float = 0.05, device: str = "auto", threads: int = 2):
        super().__init__(conf, resolve_device(device, "torch"))
        import torch

        torch.set_num_threads(threads)
        self.model = _load(arch, weights).to(self.device)
        self.arch = arch

    def _detect_batch(self, frames: list[np.ndarray]) -> list[Detections]:
        import torch

        with torch.inference_mode():
            xs = [torch.from_numpy(f).permute(2, 0, 1).float().div(255).to(self.device) for f in frames]
            outs = self.model(xs)
        res = []
        for o in outs:
            keep = o["scores"] >= self.conf
            res.append(Detections(o["boxes"][keep].cpu().numpy(), o["scores"][keep].cpu().numpy(), (o["labels"][keep] - 1).cpu().numpy()))
        return res


class _CocoDataset:
    def __init__(self, root: Path, split: str, flip: bool):
        self.root = root
        coco = json.loads((root / f"coco_{split}.json").read_text())
        self.images = coco["images"]
        self.anns: dict[int, list] = {}
        for a in coco["annotations"]:
            self.anns.setdefault(a["image_id"], []).append(a)
        self.flip = flip
        self.rng = np.random.default_rng(0)

    def __len__(self) -> int:
        return len(self.images)

    def __getitem__(self, i: int):
        import cv2
        import torch

        im = self.images[i]
        img = cv2.imread(str(self.root / im["file_name"]))[..., ::-1]
        anns = self.anns.get(im["id"], [])
        boxes = np.array([[x, y, x + w, y + h] for x, y, w, h in (a["bbox"] for a in anns)], np.float32).reshape(-1, 4)
        labels = np.array([a["category_id"] + 1 for a in anns], np.int64)
        if self.flip and self.rng.random() < 0.5:
            img = img[:, ::-1]
            w = img.shape[1]
            boxes = boxes[:, [2, 1, 0, 3]] * [-1, 1, -1, 1] + [w, 0, w, 0]
        x = torch.from_numpy(np.ascontiguousarray(img)).permute(2, 0, 1).float().div(255)
        return x, {"boxes": torch.from_numpy(boxes.astype(np.float32)), "labels": torch.from_numpy(labels)}


def train_torchvision(cfg, data: Path, run_dir: Path) -> Path:
    """Train with AdamW and a one-cycle schedule; checkpoint every epoch."""
    import torch
    from torch.utils.data import DataLoader
    from tqdm import tqdm

    torch.manual_seed(cfg.seed)
    model = _load(cfg.name, cfg.init).train() if cfg.init else build_model(cfg.name)
    if cfg.backbone_from and not cfg.init:
        n = transfer_backbone(model, cfg.backbone_from)
        print(f"backbone: copied {n} tensors from {cfg.backbone_from}")
    if cfg.name == "ssdlite":
        floor_ssd_negatives(model, cfg.min_negatives)
    device = torch.device(cfg.device)
    model.to(device)
    ds = _CocoDataset(data, "train", flip=True)
    loader = DataLoader(ds, batch_size=cfg.batch, shuffle=True, num_workers=0, collate_fn=lambda b: tuple(zip(*b)),
                        generator=torch.Generator().manual_seed(cfg.seed))
    lr = cfg.lr or (2e-3 if cfg.name == "ssdlite" else 1e-3)
    opt = torch.optim.AdamW([p for p in model.parameters() if p.requires_grad], lr=lr, weight_decay=1e-4)
    total = cfg.epochs * len(loader)
    sched = torch.optim.lr_scheduler.OneCycleLR(opt, max_lr=lr, total_steps=total, pct_start=0.1)
    ckpt_dir = run_dir / "checkpoints"
    ckpt_dir.mkdir(parents=True, exist_ok=True)
    start_epoch = 0
    last = ckpt_dir / "last.pt"
    if cfg.resume and last.is_file():
        state = torch.load(str(last), map_location=device, weights_only=False)
        model.load_state_dict(state["model"])
        opt.load_state_dict(state["opt"])
        sched.load_state_dict(state["sched"])
        start_epoch = state["epoch"] + 1
    log = run_dir / "train_log.jsonl"
    model.train()
    for epoch in range(start_epoch, cfg.epochs):
        t0, losses = time.time(), []
        bar = tqdm(loader, desc=f"{cfg.name} epoch {epoch + 1}/{cfg.epochs}", unit="batch")
        for images, targets in bar:
            images = [im.to(device) for im in images]
            targets = [{k: v.to(device) for k, v in t.items()} for t in targets]
            loss_dict = model(images, targets)
            loss = sum(loss_dict.values())
            opt.zero_grad()
            loss.backward()
            torch.nn.utils.clip_grad_norm_(model.parameters(), 10.0)
            opt.step()
            sched.step()
            losses.append(float(loss.detach()))
            bar.set_postfix(loss=f"{np.mean(losses[-20:]):.3f}", refresh=False)  # drawn at the bar's interval, not every batch
        torch.save({"model": model.state_dict(), "opt": opt.state_dict(), "sched": sched.state_dict(), "epoch": epoch}, last)
        with log.open("a") as f:
            f.write(json.dumps({"epoch": epoch + 1, "loss": float(np.mean(losses)), "seconds": round(time.time() - t0, 1)}) + "\n")
    weights = run_dir / f"{cfg.name}.pt"
    torch.save({"model": {k: v.cpu() for k, v in model.state_dict().items()}}, weights)
    return weights


def _onnx_wrapper(model):
    """The model as the exported graph runs it: a 1-image batch in, ``boxes, scores, labels`` out."""
    import torch

    class Wrapper(torch.nn.Module):
        def __init__(self, m):
            super().__init__()
            self.m = m

        def forward(self, x):
            o = self.m(list(x))[0]
            return o["boxes"], o["scores"], o["labels"]

    return Wrapper(model)


def _rpn_proposals(model, x) -> int:
    """How many proposals Faster R-CNN's RPN keeps on ``x`` (a 1-image batch); SSD has no RPN: -1."""
    import torch

    if not hasattr(model, "rpn"):
        return -1
    with torch.no_grad():
        images, _ = model.transform(list(x))
        proposals, _ = model.rpn(images, model.backbone(images.tensors))
    return len(proposals[0])


def export_torchvision_onnx(arch: str, weights: Path, out: Path, hw: tuple[int, int] = (240, 320)) -> Path:
    """Export to ONNX with outputs ``boxes, scores, labels`` (the ONNX adapter's torchvision layout).

    The graph is a trace, and a trace keeps only the Python branches its example took. torchvision's
    box decoding reshapes the box head's output to ``(proposals, classes, 4)`` only ``if box_sum > 0``:
    traced from an input on which the RPN kept no proposal, the graph keeps the 2-d ``(N, 12)``
    tensor, fails on most frames (``/m/roi_heads/Reshape_2``, input ``{N,11}``) and, where ``11 N``
    happens to divide by 4, returns wrong boxes. So Faster R-CNN is traced from an input with
    proposals, and every graph is checked against the PyTorch model on other inputs before it is kept.
    """
    import onnxruntime as ort
    import torch

    model = _load(arch, weights)

    def noise(seed):
        return torch.rand(1, 3, *hw, generator=torch.Generator().manual_seed(seed))

    wrapper = _onnx_wrapper(model).eval()
    examples = list(itertools.islice((x for x in map(noise, range(32)) if _rpn_proposals(model, x) != 0), 4))
    checks = [noise(100 + k) for k in range(8)]
    with torch.no_grad():
        expected = [wrapper(x) for x in checks]
    no_proposals = [_rpn_proposals(model, x) == 0 for x in checks]
    for dummy in examples:
        torch.onnx.export(wrapper, (dummy,), str(out), opset_version=17, input_names=["images"],
                          output_names=["boxes", "scores", "labels"], dynamo=False)
        wrapper.eval()  # the export restores the wrapper's mode, which is the model's too
        options = ort.SessionOptions()
        options.log_severity_level = 4  # the expected empty-proposal failures below are not worth a log line
        session = ort.InferenceSession(str(out), options, providers=["CPUExecutionProvider"])
        # SSD has no such branch, and where its scores tie exactly (a barely trained head) ONNX Runtime's
        # NMS keeps other boxes than torchvision's: its graph need only run
        if all(_same_outputs(session, x, want, none, compare=hasattr(model, "rpn"))
               for x, want, none in zip(checks, expected, no_proposals)):
            return out
    raise RuntimeError(f"no {arch} ONNX graph traced from {len(examples)} examples matched PyTorch on other inputs")


def _same_outputs(session, x, want, no_proposals: bool, compare: bool = True) -> bool:
    """The ONNX graph gives the PyTorch model's detections on ``x``, in whatever order among equal scores.

    Same scores (sorted), and each of the model's boxes has a twin of its label in the graph's output
    (IoU 0.9 or more). On an input where the RPN keeps no proposal a good graph cannot run (ONNX Runtime
    will not reshape the empty tensor, ``{0,-1}``; the adapter reads that as "nothing detected"): that
    counts as a match. ``compare=False``: the graph need only run.
    """
    try:
        boxes, scores, labels = session.run(None, {"images": x.numpy()})
    except Exception as e:  # noqa: BLE001 - onnxruntime raises its own, untyped, errors
        return no_proposals and "{0,-1}" in str(e)
    if not compare:
        return True
    w_boxes, w_scores, w_labels = (t.numpy() for t in want)
    if boxes.shape != w_boxes.shape or not np.allclose(np.sort(scores), np.sort(w_scores), atol=1e-3):
        return False
    for box, label in zip(w_boxes, w_labels):
        twins = boxes[labels == label]
        lo, hi = np.maximum(twins[:, :2], box[:2]), np.minimum(twins[:, 2:], box[2:])
        inter = np.prod(np.clip(hi - lo, 0, None), axis=1)
        union = np.prod(twins[:, 2:] - twins[:, :2], axis=1) + np.prod(box[2:] - box[:2]) - inter
        if not len(twins) or (inter / np.maximum(union, 1e-9)).max() < 0.9:
            return False
    return True


def save_compact(weights: Path | str, out: Path | str) -> Path:
    """Write a state dict small enough to ship: weight matrices in int8, other floats in float16.

    Every float tensor of 2+ dimensions and 4,096+ values is stored as int8 with
    one float16 scale per output row (symmetric); :func:`read_state` turns it
    back into float32, so inference runs in float32. Faster R-CNN: 76 -> 19 MB,
    validation mAP@0.5 unchanged to within 0.002.
    """
    import torch

    plain, q8, scales = {}, {}, {}
    state = read_state(weights)
    for k, v in state.items():
        if v.is_floating_point() and v.dim() >= 2 and v.numel() >= 4096:
            rows = v.float().reshape(v.shape[0], -1)
            scale = rows.abs().amax(1).clamp_min(1e-12) / 127.0
            q8[k] = torch.round(rows / scale[:, None]).to(torch.int8).reshape(v.shape)
            scales[k] = scale.half()
        else:
            plain[k] = v.half() if v.is_floating_point() else v
    torch.save({"model": plain, "int8": q8, "int8_scale": scales, "order": list(state)}, str(out))
    return Path(out)
