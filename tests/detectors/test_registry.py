import subprocess
import sys

import numpy as np
import pytest

from detectors.base import Detections, DetectorError, check_frame
from detectors.registry import make_detector


def test_importing_the_registry_loads_no_framework():
    code = "import sys, detectors.registry; print(any(m in sys.modules for m in ('torch', 'ultralytics', 'onnxruntime')))"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"


def test_unknown_name_lists_known_names():
    with pytest.raises(DetectorError) as e:
        make_detector("yolov8")
    assert "did you mean" in str(e.value) and "ssdlite" in str(e.value)


def test_missing_onnx_beside_its_checkpoint_says_how_to_export(tmp_path):
    (tmp_path / "frcnn.pt").write_bytes(b"x" * 2048)
    with pytest.raises(DetectorError, match="harness detectors export frcnn"):
        make_detector("frcnn-onnx", weights=tmp_path / "frcnn.onnx")


def test_missing_weights(tmp_path):
    with pytest.raises(DetectorError, match="not found"):
        make_detector("yolov8n-onnx", weights=tmp_path / "nope.onnx")


@pytest.mark.parametrize("name", ["yolov8n", "yolov8n-onnx", "ssdlite", "frcnn"])
def test_corrupt_weights(tmp_path, name):
    bad = tmp_path / "bad.bin"
    bad.write_bytes(np.random.default_rng(0).bytes(4096))
    with pytest.raises(DetectorError, match="could not load"):
        make_detector(name, weights=bad)


def test_empty_weights_file(tmp_path):
    empty = tmp_path / "empty.onnx"
    empty.write_bytes(b"")
    with pytest.raises(DetectorError, match="too small"):
        make_detector("yolov8n-onnx", weights=empty)


@pytest.mark.parametrize(
    "frame, msg",
    [
        (np.zeros((240, 320, 3), np.float32), "uint8"),
        (np.zeros((240, 320), np.uint8), "shape"),
        (np.zeros((240, 320, 4), np.uint8), "shape"),
        ([[1, 2, 3]], "numpy array"),
    ],
)
def test_bad_frames_are_rejected(frame, msg):
    with pytest.raises(DetectorError, match=msg):
        check_frame(frame)


def test_detections_format():
    d = Detections([[0, 0, 10, 10], [5, 5, 20, 30]], [0.3, 0.8], [0, 1])
    assert d.class_names == ["vehicle", "decoy"]
    assert d.best(0)[1] == pytest.approx(0.3)
    assert d.best(1)[1] == pytest.approx(0.8)
    assert Detections().best(0) is None
    with pytest.raises(ValueError):
        Detections([[0, 0, 1, 1]], [0.1, 0.2], [0, 0])


def test_an_export_made_at_set_up_is_versioned_by_its_source(tmp_path, monkeypatch):
    """frcnn.onnx is exported on each machine and is not the same bytes twice: its version is frcnn.pt's."""
    import hashlib

    import detectors.registry as registry

    monkeypatch.setattr(registry, "WEIGHTS_DIR", tmp_path)
    (tmp_path / "frcnn.pt").write_bytes(b"trained weights")
    versions = set()
    for export in (b"one export", b"another export of the same weights"):
        (tmp_path / "frcnn.onnx").write_bytes(export)
        versions.add(registry.detector_version("frcnn-onnx"))
    assert versions == {hashlib.sha256(b"trained weights").hexdigest()[:12]}
    (tmp_path / "frcnn.pt").write_bytes(b"retrained weights")
    assert registry.detector_version("frcnn-onnx") != versions.pop()  # retraining still shows
    (tmp_path / "yolov8n.onnx").write_bytes(b"a committed export")  # a committed file is its own version
    assert registry.detector_version("yolov8n-onnx") == hashlib.sha256(b"a committed export").hexdigest()[:12]
