"""Ship a trained detector: its weights, ONNX export and card into ``detectors/weights/``.

``harness detectors train NAME`` ships at the end of a training unless told ``--no-install``. A run
trained with ``--no-install`` is a candidate: it is measured first (``harness detectors evaluate``,
``false-positives``, the premise suite) and shipped afterwards with ``harness detectors ship NAME --run
DIR``, which adds those measurements to its card. Every measurement is checked against the run's own
weights before anything is copied, and each file is written beside its target and moved over it, so a
refused or failed ship leaves the shipped detector as it was.
"""

from __future__ import annotations

import filecmp
import json
import os
import shutil
from dataclasses import dataclass
from pathlib import Path

from .base import DetectorError
from .registry import WEIGHTS_DIR, versioned_weights, weights_fingerprint

__all__ = ["RunFiles", "run_files", "install", "evaluation_figures", "false_positive_figures", "first_frame_figures"]

# where a training run leaves its weights and export (for runs whose card predates ``card["files"]``)
_LAYOUT = {
    "yolov8n": ("train/weights/best.pt", "train/weights/best.onnx"),
    "ssdlite": ("ssdlite-compact.pt", "ssdlite.onnx"),
    "frcnn": ("frcnn-compact.pt", "frcnn.onnx"),
    "yolox-nano": ("yolox-nano.pt", "yolox-nano.onnx"),
}


@dataclass(frozen=True)
class RunFiles:
    """The files of one training run (``runs/detectors/NAME``) that shipping copies.

    :param card: the run's card (``card.json``, written by training).
    :param weights: the checkpoint (shipped as ``NAME.pt``).
    :param onnx: its ONNX export (shipped as ``NAME.onnx``).
    :param plot: its confidence-against-height plot.
    """

    card: dict
    weights: Path
    onnx: Path
    plot: Path

    @property
    def version(self) -> str:
        """The version results will record for these weights once shipped.

        The fingerprint of the file the in-loop entry ``NAME-onnx`` is versioned by: its ONNX file, or
        for ``frcnn-onnx`` (whose export is not committed) the checkpoint.
        """
        versioned = versioned_weights(f"{self.card['name']}-onnx")
        return weights_fingerprint(self.onnx if str(versioned).endswith(".onnx") else self.weights)

    def holds(self, path: Path | str) -> bool:
        """Whether ``path`` is this run's weights or export (the same file, or a copy of it)."""
        path = Path(path)
        return path.is_file() and any(path.resolve() == f.resolve() or filecmp.cmp(path, f, shallow=False)
                                      for f in (self.weights, self.onnx))


def run_files(name: str, run_dir: Path | str) -> RunFiles:
    """Find and check a training run's card, weights, export and plot.

    :param name: the trained model (yolov8n, ssdlite, frcnn or yolox-nano).
    :param run_dir: the run's folder, ``OUT/NAME`` of ``harness detectors train NAME --out OUT``.
    """
    if name not in _LAYOUT:
        raise DetectorError(f"cannot ship {name!r}; trainable: {', '.join(_LAYOUT)}")
    run_dir = Path(run_dir)
    card_path = run_dir / "card.json"
    if not card_path.is_file():
        raise DetectorError(f"no training run at {run_dir} (no card.json): train one with "
                            f"`harness detectors train {name} --out {run_dir.parent} --no-install`")
    card = json.loads(card_path.read_text())
    if card.get("name") != name:
        raise DetectorError(f"{run_dir} trained {card.get('name')!r}, not {name!r}")
    files = card.get("files") or {}
    default_weights, default_onnx = _LAYOUT[name]
    weights = run_dir / files.get("weights", default_weights)
    onnx = run_dir / files.get("onnx", default_onnx)
    plot = run_dir / "confidence_vs_height.png"
    for what, path in (("weights", weights), ("ONNX export", onnx), ("confidence plot", plot)):
        if not path.is_file():
            raise DetectorError(f"{run_dir}: its {what} {path.name} is missing")
    return RunFiles(card, weights, onnx, plot)


def _measured_json(path: Path, run: RunFiles, command: str) -> dict:
    """Read a measuring command's JSON output, refusing one measured on other weights than the run's."""
    if path.is_dir():
        path = path / "results.json"
    if not path.is_file():
        raise DetectorError(f"no `harness {command}` output at {path}")
    try:
        measured = json.loads(path.read_text())
    except ValueError as e:
        raise DetectorError(f"{path} is not JSON: {e}") from None
    weights = measured.get("weights")
    if not weights:
        raise DetectorError(f"{path} measured the shipped weights, not a candidate: run `harness {command}` "
                            f"with --weights {run.onnx}")
    if not run.holds(weights):
        raise DetectorError(f"{path} measured {weights}, which is not this run's weights ({run.weights}) "
                            f"or their export ({run.onnx})")
    return measured


def evaluation_figures(path: Path | str, run: RunFiles) -> dict:
    """The figures of ``harness detectors evaluate --weights W --out PATH``, checked to be of ``run``."""
    measured = _measured_json(Path(path), run, "detectors evaluate")
    (figures,) = measured["summary"].values()
    return {"source": str(path), "data": measured["data"], "split": measured["split"], "figures": figures}


def false_positive_figures(path: Path | str, run: RunFiles) -> dict:
    """The count of ``harness detectors false-positives --weights W --out DIR``, checked to be of ``run``."""
    measured = _measured_json(Path(path), run, "detectors false-positives")
    (background,) = measured["background_false_positives"].values()
    return {"source": str(path), "n": measured["n"], "seed": measured["seed"], "score": measured["score"],
            "views": background["views"], "with_vehicle_box": background["with_vehicle_box"], "rate": background["rate"]}


def first_frame_figures(path: Path | str, run: RunFiles) -> dict:
    """Each cell's figures from ``harness first-frames SUITE --weights W --out PATH``, checked to be of ``run``."""
    measured = _measured_json(Path(path), run, "first-frames")
    return {"source": str(path), "suite": measured["suite"], "episodes": measured["episodes"], "cells": measured["cells"]}


def _replace(dst: Path, src: Path | None = None, text: str | None = None) -> None:
    """Write ``dst`` beside itself (a copy of ``src``, or ``text``) and move it over, so it is never half-written."""
    tmp = dst.with_name(dst.name + ".shipping")
    if src is not None:
        shutil.copy2(src, tmp)
    else:
        tmp.write_text(text)
    os.replace(tmp, dst)


def install(name: str, run: RunFiles, card: dict, weights_dir: Path | str = WEIGHTS_DIR) -> Path:
    """Copy a run's weights, export and plot into ``weights_dir`` with ``card``, and redraw the shipped curves.

    The card goes last: until it is written, the old card still describes the old figures, and a ship
    that fails part-way is finished by running it again. Returns the card's path.
    """
    weights_dir = Path(weights_dir)
    weights_dir.mkdir(parents=True, exist_ok=True)
    _replace(weights_dir / f"{name}.pt", run.weights)
    _replace(weights_dir / f"{name}.onnx", run.onnx)  # copied after the .pt, so setup.sh sees it as current
    _replace(weights_dir / f"{name}_confidence_vs_height.png", run.plot)
    card_path = weights_dir / f"{name}.json"
    _replace(card_path, text=json.dumps(card, indent=2) + "\n")
    from .evaluate import plot_shipped_curves

    plot_shipped_curves(weights_dir)
    return card_path
