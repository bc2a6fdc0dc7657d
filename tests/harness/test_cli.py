"""What the informational commands print."""

from detectors.registry import detector_version
from harness.cli import main


def test_detectors_list_names_each_entry_version(capsys):
    main(["detectors", "list"])
    text = capsys.readouterr().out
    for name in ("yolov8n-onnx", "ssdlite-onnx", "frcnn-onnx", "yolox-nano-onnx"):
        version = detector_version(name)
        if version:  # the version results record: a resumed run re-runs episodes of another one
            assert version in text, (name, version)
