"""The training command end to end on a tiny rendered data set (quality is tested elsewhere)."""

import json

import numpy as np
import pytest

from detectors.base import DetectorError
from detectors.dataset import DatasetConfig, render_dataset
from detectors.registry import make_detector
from detectors.train import TrainConfig, train_detector


@pytest.fixture(scope="module")
def tiny_dataset(world, tmp_path_factory):
    out = tmp_path_factory.mktemp("ds") / "tiny"
    render_dataset(DatasetConfig(out=str(out), train=6, val=3, seed=123), world=world)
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


@pytest.mark.parametrize("name", ["ssdlite", "yolov8n"])
def test_train_validate_export(tiny_dataset, tmp_path, name):
    cfg = TrainConfig(name=name, data=str(tiny_dataset), epochs=1, batch=4, out=str(tmp_path), install=False)
    card = train_detector(cfg, command="test")
    assert 0.0 <= card["val_map50_vehicle"] <= 1.0 and card["dataset"]["train"] == 6
    assert (tmp_path / name / "confidence_vs_height.png").is_file()
    onnx = next((tmp_path / name).rglob("*.onnx"))
    det = make_detector("onnx", weights=onnx)
    out = det.detect(np.zeros((240, 320, 3), np.uint8))
    assert out.boxes.shape[1] == 4


def test_unknown_trainable_and_missing_dataset(tmp_path):
    with pytest.raises(DetectorError, match="trainable"):
        train_detector(TrainConfig(name="onnx"))
    with pytest.raises(DetectorError, match="no data set"):
        train_detector(TrainConfig(name="ssdlite", data=str(tmp_path / "none")))
