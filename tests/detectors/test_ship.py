"""`harness detectors ship`: a training run's weights and card go into the weights folder with the figures
measured on them, and only figures measured on those weights are taken."""

import json

import pytest

from detectors import registry
from detectors.registry import weights_fingerprint
from harness.cli import main

CURVE = [{"lo": 0, "hi": 16, "n": 2, "mean": 0.4, "median": 0.4}, {"lo": 16, "hi": 1000, "n": 5, "mean": 0.9, "median": 0.95}]


@pytest.fixture
def weights_dir(tmp_path, monkeypatch):
    shipped = tmp_path / "weights"
    monkeypatch.setattr(registry, "WEIGHTS_DIR", shipped)
    return shipped


@pytest.fixture
def run(tmp_path):
    """What `harness detectors train ssdlite --out OUT --no-install` leaves in OUT/ssdlite (the files' bytes stand in)."""
    run = tmp_path / "runs" / "ssdlite"
    run.mkdir(parents=True)
    (run / "ssdlite-compact.pt").write_bytes(b"candidate weights")
    (run / "ssdlite.onnx").write_bytes(b"candidate export")
    (run / "confidence_vs_height.png").write_bytes(b"png")
    (run / "card.json").write_text(json.dumps({"name": "ssdlite", "command": "harness detectors train ssdlite --no-install",
                                               "confidence_by_height": CURVE,
                                               "files": {"weights": "ssdlite-compact.pt", "onnx": "ssdlite.onnx"}}))
    return run


def _false_positives(folder, weights, with_box=2):
    folder.mkdir(parents=True)
    counts = {"views": 199, "with_vehicle_box": with_box, "rate": with_box / 199, "hits": []}
    (folder / "results.json").write_text(json.dumps({"n": 200, "seed": 0, "score": 0.5, "weights": str(weights) if weights else None,
                                                     "background_false_positives": {"ssdlite-onnx": counts}}))
    return folder


def _ship(capsys, *argv, code=0):
    try:
        main(["detectors", "ship", *map(str, argv)])
    except SystemExit as e:
        assert e.code == code, capsys.readouterr()
    else:
        assert code == 0
    out = capsys.readouterr()
    return " ".join((out.out + out.err).split())


def test_ship_copies_the_run_and_records_what_was_measured_on_it(capsys, tmp_path, weights_dir, run):
    fp = _false_positives(tmp_path / "fp", run / "ssdlite.onnx")
    first = tmp_path / "first-frames.json"
    cell = {"suite": "false-target", "cell": "block", "subject": "decoy", "conf ssdlite-onnx": 0.4, "vehicle 0.5+ ssdlite-onnx": 0.5}
    first.write_text(json.dumps({"suite": "false-target", "episodes": 30, "weights": str(run / "ssdlite.onnx"), "cells": [cell]}))
    text = _ship(capsys, "ssdlite", "--run", run, "--false-positives", fp, "--first-frames", first)
    version = registry.detector_version("ssdlite-onnx")  # what results record: the in-loop ONNX file's fingerprint
    assert version == weights_fingerprint(run / "ssdlite.onnx")
    assert version in text and "2/199" in text and "false-target / block (decoy)" in text and "0.5+ in 50%" in text
    assert (weights_dir / "ssdlite.pt").read_bytes() == b"candidate weights"
    assert (weights_dir / "ssdlite.onnx").read_bytes() == b"candidate export"
    assert (weights_dir / "confidence_vs_height.png").is_file()  # the shipped curves, redrawn from the cards
    card = json.loads((weights_dir / "ssdlite.json").read_text())
    assert card["version"] == version and card["command"].startswith("harness detectors train")
    assert card["installed"] == f"by harness detectors ship ssdlite --run {run} --false-positives {fp} --first-frames {first}"
    assert card["measured"]["false_positives"][str(fp)]["with_vehicle_box"] == 2
    assert card["measured"]["first_frames"][str(first)]["cells"] == [cell]

    # the premise suite runs on shipped weights: its episodes are added by a second ship, which keeps the rest
    premise = tmp_path / "premise"
    premise.mkdir()
    episodes = [{"id": f"premise/near day/ssdlite-onnx/oracle/{i}", "suite": "premise", "policy": "oracle",
                 "detector": "ssdlite-onnx", "detector_version": v, "success": ok, "final_conf": 0.97,
                 "conditions": {"lighting": "day", "weather": "clear", "route": "near"}}
                for i, (v, ok) in enumerate([(version, True), (version, False), ("0123456789ab", True)])]
    (premise / "results.jsonl").write_text("".join(json.dumps(e) + "\n" for e in episodes))
    text = _ship(capsys, "ssdlite", "--run", run, "--premise", premise)
    assert "static 1/2" in text  # the episode of other weights is not counted
    card = json.loads((weights_dir / "ssdlite.json").read_text())
    assert card["measured"]["premise"][str(premise)]["ssdlite-onnx"]["daylight: clear, overcast, rain, static"]["episodes"] == 2
    assert str(fp) in card["measured"]["false_positives"]


def test_ship_refuses_figures_of_other_weights_and_leaves_the_shipped_detector(capsys, tmp_path, weights_dir, run):
    weights_dir.mkdir()
    (weights_dir / "ssdlite.pt").write_bytes(b"shipped weights")
    (weights_dir / "ssdlite.json").write_text('{"name": "ssdlite"}')
    before = {p.name: p.read_bytes() for p in weights_dir.iterdir()}
    other = tmp_path / "other.onnx"
    other.write_bytes(b"another export")

    text = _ship(capsys, "ssdlite", "--run", run, "--false-positives", _false_positives(tmp_path / "fp", other), code=2)
    assert "not this run's weights" in text and "other.onnx" in text
    text = _ship(capsys, "ssdlite", "--run", run, "--false-positives", _false_positives(tmp_path / "fp0", None), code=2)
    assert "measured the shipped weights" in text and "--weights" in text
    assert "no `harness detectors false-positives` output" in _ship(capsys, "ssdlite", "--run", run, "--false-positives", tmp_path / "none", code=2)
    (tmp_path / "premise").mkdir()
    assert "no premise run" in _ship(capsys, "ssdlite", "--run", run, "--premise", tmp_path / "premise", code=2)
    (tmp_path / "premise" / "results.jsonl").write_text("")
    assert "no premise episodes of version" in _ship(capsys, "ssdlite", "--run", run, "--premise", tmp_path / "premise", code=2)
    assert "trained 'ssdlite', not 'frcnn'" in _ship(capsys, "frcnn", "--run", run, code=2)
    assert "no training run" in _ship(capsys, "ssdlite", "--run", tmp_path, code=2)
    (run / "ssdlite.onnx").unlink()
    assert "ONNX export ssdlite.onnx is missing" in _ship(capsys, "ssdlite", "--run", run, code=2)
    assert {p.name: p.read_bytes() for p in weights_dir.iterdir()} == before
