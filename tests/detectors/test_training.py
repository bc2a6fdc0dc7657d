"""The training command end to end on a tiny rendered data set (quality is tested elsewhere)."""

import json
from dataclasses import replace

import numpy as np
import pytest

from detectors.base import DetectorError
from detectors.dataset import DatasetConfig, render_dataset
from detectors.registry import WEIGHTS_DIR, make_detector
from detectors.ship import run_files
from detectors.torchvision_models import build_model, transfer_backbone
from detectors.train import TrainConfig, lineage, train_detector


@pytest.fixture(scope="module")
def tiny_dataset(world, tmp_path_factory):
    out = tmp_path_factory.mktemp("ds") / "tiny"
    render_dataset(DatasetConfig(out=str(out), train=6, val=3, seed=123), world=world,
                   command="harness detectors dataset --train 6 --val 3 --seed 123")
    return out


def test_dataset_layout(tiny_dataset):
    meta = json.loads((tiny_dataset / "dataset.json").read_text())
    assert meta["counts"]["images"] == 9
    assert len(list((tiny_dataset / "images" / "train").glob("*.jpg"))) == 6
    assert (tiny_dataset / "coco_val.json").is_file() and "names:" in (tiny_dataset / "data.yaml").read_text()
    for label in (tiny_dataset / "labels" / "train").glob("*.txt"):
        for line in label.read_text().splitlines():
            cls, *box = line.split()
            assert cls in ("0", "1") and all(0.0 <= float(v) <= 1.0 for v in box)


@pytest.mark.parametrize("name", ["ssdlite", "yolov8n", "frcnn", "yolox-nano"])
def test_train_validate_export(tiny_dataset, tmp_path, name):
    backbone = str(WEIGHTS_DIR / "ssdlite.pt") if name == "frcnn" and (WEIGHTS_DIR / "ssdlite.pt").is_file() else ""
    cfg = TrainConfig(name=name, data=str(tiny_dataset), epochs=1, batch=4, out=str(tmp_path), install=False, backbone_from=backbone)
    card = train_detector(cfg, command="test")
    assert card["backbone_from"] == (backbone or None)
    assert 0.0 <= card["val_map50_vehicle"] <= 1.0 and card["dataset"]["train"] == 6
    assert card["dataset"]["command"] == "harness detectors dataset --train 6 --val 3 --seed 123"
    assert (tmp_path / name / "confidence_vs_height.png").is_file()
    run = run_files(name, tmp_path / name)  # what `harness detectors ship` would copy
    assert run.card["files"] == card["files"] and run.weights.is_file() and run.version
    onnx = next((tmp_path / name).rglob("*.onnx"))
    assert run.onnx == onnx
    det = make_detector("onnx", weights=onnx)
    out = det.detect(np.zeros((240, 320, 3), np.uint8))
    assert out.boxes.shape[1] == 4


def test_unknown_trainable_and_missing_dataset(tmp_path):
    with pytest.raises(DetectorError, match="trainable"):
        train_detector(TrainConfig(name="onnx"))
    with pytest.raises(DetectorError, match="no data set"):
        train_detector(TrainConfig(name="ssdlite", data=str(tmp_path / "none")))


@pytest.mark.skipif(not (WEIGHTS_DIR / "ssdlite.pt").is_file(), reason="SSDlite weights not shipped")
def test_frcnn_backbone_starts_from_ssdlite():
    import torch

    from detectors.torchvision_models import read_state

    ssd = read_state(WEIGHTS_DIR / "ssdlite.pt")  # plain or compact: the same float tensors
    model = build_model("frcnn")
    first = model.state_dict()["backbone.body.0.0.weight"].clone()
    n = transfer_backbone(model, WEIGHTS_DIR / "ssdlite.pt")
    assert n > 100
    got = model.state_dict()["backbone.body.0.0.weight"]
    assert torch.equal(got, ssd["backbone.features.0.0.0.weight"].float()) and not torch.equal(got, first)


def test_backbone_from_is_checked(tmp_path):
    bad = tmp_path / "bad.pt"
    bad.write_bytes(b"not a checkpoint")
    with pytest.raises(DetectorError):
        transfer_backbone(build_model("frcnn"), bad)
    with pytest.raises(DetectorError, match="frcnn only"):
        train_detector(TrainConfig(name="ssdlite", data=str(tmp_path), backbone_from=str(bad)))


def test_shipped_curves_plot_every_card(tmp_path):
    from detectors.evaluate import plot_shipped_curves

    curve = [{"lo": 0, "hi": 16, "n": 3, "mean": 0.2, "median": 0.2}, {"lo": 16, "hi": 64, "n": 4, "mean": 0.9, "median": 0.9}]
    for name in ("a", "b"):
        (tmp_path / f"{name}.json").write_text(json.dumps({"name": name, "confidence_by_height": curve}))
    out = plot_shipped_curves(tmp_path)
    assert out == tmp_path / "confidence_vs_height.png" and out.stat().st_size > 1000
    with pytest.raises(ValueError, match="no detector cards"):
        plot_shipped_curves(tmp_path / "empty")


def test_lineage_flattens_nested_and_flat_cards():
    root = {"name": "m", "version": "a", "command": "c0", "measured": {"x": 1}, "fine_tuned_from": None}
    nested = {"name": "m", "version": "b", "command": "c1", "dataset": {"command": "d1", "counts": {}},
              "confidence_by_height": [], "fine_tuned_from": {"name": "m", "version": "ab", "fine_tuned_from": root}}
    chain = lineage(nested)
    assert [a["version"] for a in chain] == ["b", "ab", "a"]
    assert chain[0] == {"name": "m", "version": "b", "command": "c1", "dataset": "d1"}
    # a card already flat: its list continues the chain
    flat = {"name": "m", "version": "c", "fine_tuned_from": chain}
    assert [a["version"] for a in lineage(flat)] == ["c", "b", "ab", "a"]
    assert lineage(None) == [] and lineage({"weights": "w.pt"}) == [{"weights": "w.pt"}]


@pytest.mark.skipif(not (WEIGHTS_DIR / "ssdlite.pt").is_file(), reason="SSDlite weights not shipped")
def test_fine_tune_records_its_parent(tiny_dataset, tmp_path):
    cfg = TrainConfig(name="ssdlite", data=str(tiny_dataset), epochs=1, batch=4, out=str(tmp_path), install=False,
                      init=str(WEIGHTS_DIR / "ssdlite.pt"), lr=1e-5)
    card = train_detector(cfg, command="test")
    parent = card["fine_tuned_from"][0]
    assert parent["name"] == "ssdlite" and parent["command"].startswith("harness detectors train")
    assert "confidence_by_height" not in parent and "measured" not in parent  # a summary, not the parent's whole card
    # from a candidate not yet shipped: its parent is that run's card
    candidate = run_files("ssdlite", tmp_path / "ssdlite").weights
    again = train_detector(replace(cfg, init=str(candidate), out=str(tmp_path / "again")), command="test again")
    assert [a["command"] for a in again["fine_tuned_from"][:2]] == ["test", card["fine_tuned_from"][0]["command"]]
    assert all(isinstance(a, dict) and "fine_tuned_from" not in a for a in again["fine_tuned_from"])  # flat, however deep


def test_compact_weights_round_trip(tmp_path):
    import torch

    from detectors.torchvision_models import read_state, save_compact

    state = build_model("frcnn").state_dict()
    full = tmp_path / "full.pt"
    torch.save({"model": state}, full)
    small = save_compact(full, tmp_path / "small.pt")
    assert small.stat().st_size < full.stat().st_size / 3
    back = read_state(small)
    assert back.keys() == state.keys()
    for k, v in state.items():
        assert back[k].shape == v.shape
        if v.is_floating_point():
            tol = float(v.abs().max()) / 100 + 1e-6  # int8 per row: error under a 254th of the row's range
            assert torch.allclose(back[k].float(), v, atol=tol), k
        else:
            assert torch.equal(back[k], v), k


def _assigner_case():
    """Two objects on a stride-8 grid of anchors with imperfect predicted boxes (IoU < 1)."""
    import torch

    torch.manual_seed(0)
    ys, xs = torch.meshgrid(torch.arange(4, 64, 8.0), torch.arange(4, 64, 8.0), indexing="ij")
    anchors = torch.stack([xs.flatten(), ys.flatten()], 1)  # (64, 2) anchor centres, stride 8
    gt = torch.tensor([[[10.0, 10.0, 30.0, 26.0], [36.0, 30.0, 60.0, 50.0]]])  # two objects
    labels = torch.tensor([[[0.0], [1.0]]])
    jitter = torch.randn(1, 64, 4) * 3
    pd_boxes = torch.cat([anchors - 9, anchors + 9], 1)[None] + jitter  # imperfect boxes: IoU < 1
    pd_scores = torch.rand(1, 64, 2) * 0.5
    mask = torch.ones(1, 2, 1)
    return pd_scores, pd_boxes, anchors, labels, gt, mask


def test_peak_score_targets_reach_one_for_each_objects_best_anchor():
    import torch
    from ultralytics.utils.tal import TaskAlignedAssigner

    from detectors.yolo_train import peak_score_assigner

    args = _assigner_case()
    _, _, iou_t, fg, idx = TaskAlignedAssigner(topk=5, num_classes=2)(*args)
    _, _, peak_t, fg2, idx2 = peak_score_assigner()(topk=5, num_classes=2)(*args)
    assert torch.equal(fg, fg2) and torch.equal(idx, idx2)  # the same assignment
    for j in range(2):
        sel = fg[0] & (idx[0] == j)
        assert 0 < iou_t[0, sel].max() < 0.99  # ultralytics: capped at the best box IoU
        assert peak_t[0, sel].max() == pytest.approx(1.0)
        ratio = peak_t[0, sel].sum(-1) / iou_t[0, sel].sum(-1)
        assert torch.allclose(ratio, ratio[0])  # ranking kept: one scale per object


def test_binary_score_targets_are_one_for_every_assigned_anchor_of_its_class():
    import torch
    from ultralytics.utils.tal import TaskAlignedAssigner

    from detectors.yolo_train import binary_score_assigner

    args = _assigner_case()
    labels, _, iou_t, fg, idx = TaskAlignedAssigner(topk=5, num_classes=2)(*args)
    labels2, _, bin_t, fg2, idx2 = binary_score_assigner()(topk=5, num_classes=2)(*args)
    assert torch.equal(fg, fg2) and torch.equal(idx, idx2) and torch.equal(labels, labels2)
    assert fg[0].sum() > 2 and iou_t[0, fg[0]].amax(-1).min() < 0.5  # several anchors, some far from 1
    expected = torch.nn.functional.one_hot(labels[0].long(), 2).float() * fg[0, :, None]
    assert torch.equal(bin_t[0], expected)  # 1 for the object's class on its anchors, 0 elsewhere


def test_yolox_binary_class_targets_keep_the_assignment_and_drop_the_iou():
    import torch

    from detectors.yolox_train import binary_class_targets, build_yolox

    torch.manual_seed(0)
    model, _ = build_yolox()
    model.train()
    x = torch.rand(2, 3, 128, 128) * 255
    labels = torch.zeros(2, 4, 5)
    labels[:, 0] = torch.tensor([0.0, 40, 50, 30, 20])  # class, cx, cy, w, h in pixels
    labels[:, 1] = torch.tensor([1.0, 90, 80, 24, 40])

    def targets_seen():
        """The targets YOLOX's BCE loss gets: (objectness, class) for the batch."""
        seen = []
        hook = model.head.bcewithlog_loss.register_forward_hook(lambda _m, args, _out: seen.append(args[1].detach().clone()))
        model(x, labels)
        hook.remove()
        return seen

    obj_iou, cls_iou = targets_seen()
    binary_class_targets(model.head)
    obj_bin, cls_bin = targets_seen()
    assert torch.equal(obj_iou, obj_bin) and cls_iou.shape == cls_bin.shape  # the same anchors assigned
    assert len(cls_iou) > 2 and 0 < cls_iou.max() < 1  # YOLOX's own: one-hot times the box's IoU
    assert torch.equal(cls_bin, (cls_iou > 0).float())  # binary: 1 for the object's class, 0 elsewhere
    assert torch.equal(cls_bin.sum(1), torch.ones(len(cls_bin)))


def test_score_target_is_checked(tmp_path):
    with pytest.raises(DetectorError, match="yolov8n and yolox-nano only"):
        train_detector(TrainConfig(name="ssdlite", data=str(tmp_path), score_target="peak"))
    with pytest.raises(DetectorError, match="one of iou, peak, binary"):
        train_detector(TrainConfig(name="yolov8n", data=str(tmp_path), score_target="max"))
    with pytest.raises(DetectorError, match="yolox-nano must be one of iou, binary"):
        train_detector(TrainConfig(name="yolox-nano", data=str(tmp_path), score_target="peak"))


def test_training_device_is_checked(tmp_path):
    import torch

    with pytest.raises(DetectorError, match="cpu, cuda or auto"):
        train_detector(TrainConfig(name="yolov8n", data=str(tmp_path), device="tpu"))
    if not torch.cuda.is_available():
        with pytest.raises(DetectorError, match="no CUDA GPU"):
            train_detector(TrainConfig(name="yolov8n", data=str(tmp_path), device="cuda"))


def _ssd_losses(model, targets):
    import torch

    torch.manual_seed(0)
    images = [torch.rand(3, 240, 320) for _ in targets]
    return model(images, targets)


def test_ssd_negative_floor_teaches_on_images_without_objects():
    import torch

    from detectors.torchvision_models import floor_ssd_negatives

    model = build_model("ssdlite").train()
    empty = {"boxes": torch.zeros((0, 4)), "labels": torch.zeros((0,), dtype=torch.int64)}
    busy = {"boxes": torch.tensor([[10.0 + 30 * i, 20.0, 60.0 + 30 * i, 120.0] for i in range(8)]),
            "labels": torch.ones(8, dtype=torch.int64)}
    plain_empty = _ssd_losses(model, [empty, empty])["classification"]  # two images: batch norm needs more than one
    plain_busy = _ssd_losses(model, [busy, busy])["classification"]
    floor_ssd_negatives(model, 32)
    # torchvision's SSD takes 3 negatives per matched anchor: none at all from an empty image
    assert float(plain_empty.detach()) == 0.0 and float(_ssd_losses(model, [empty, empty])["classification"].detach()) > 0.0
    # eight boxes match far more than 32 / 3 anchors, so the floor adds nothing there
    assert torch.isclose(_ssd_losses(model, [busy, busy])["classification"], plain_busy)


def test_min_negatives_is_checked(tmp_path):
    from harness.cli import main

    with pytest.raises(SystemExit) as e:
        main(["detectors", "train", "yolov8n", "--data", str(tmp_path), "--min-negatives", "8"])
    assert e.value.code == 2
    with pytest.raises(DetectorError, match="--min-negatives must be 0 or more"):
        train_detector(TrainConfig(name="ssdlite", data=str(tmp_path), min_negatives=-1, install=False))


@pytest.mark.skipif(not (WEIGHTS_DIR / "frcnn.pt").is_file(), reason="Faster R-CNN weights not shipped")
def test_frcnn_is_traced_from_an_input_with_proposals(tmp_path):
    """A trace from an input on which the RPN keeps no proposal bakes in a 2-d box tensor; the export check catches it."""
    import onnxruntime as ort
    import torch

    from detectors.torchvision_models import _load, _onnx_wrapper, _rpn_proposals, _same_outputs

    model = _load("frcnn", WEIGHTS_DIR / "frcnn.pt")
    noise = [torch.rand(1, 3, 240, 320, generator=torch.Generator().manual_seed(k)) for k in range(16)]
    counts = [_rpn_proposals(model, x) for x in noise]
    empty, x = noise[counts.index(0)], noise[next(i for i, n in enumerate(counts) if n % 4)]  # 11 n not a multiple of 4
    wrapper = _onnx_wrapper(model).eval()
    with torch.no_grad():
        want = wrapper(x)
    sessions = {}
    for name, example in (("bad", empty), ("good", x)):
        torch.onnx.export(wrapper, (example,), str(tmp_path / f"{name}.onnx"), opset_version=17, input_names=["images"],
                          dynamo=False)
        wrapper.eval()
        sessions[name] = ort.InferenceSession(str(tmp_path / f"{name}.onnx"), providers=["CPUExecutionProvider"])
    with pytest.raises(Exception, match="Reshape"):  # the 2-d (n, 12) box tensor, sliced to (n, 11), reshaped to (-1, 4)
        sessions["bad"].run(None, {"images": x.numpy()})
    assert not _same_outputs(sessions["bad"], x, want, no_proposals=False)
    assert _same_outputs(sessions["good"], x, want, no_proposals=False)
