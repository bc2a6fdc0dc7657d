"""A detector's measured response, and a stand-in detector that answers with it.

:func:`measure_response` renders the target centred at a range of zooms on every road, in each
lighting x weather condition, runs a real detector on each frame and keeps its best vehicle
score (0 when it finds none) per condition and box-height bin: a :class:`ResponseTable`.
:class:`ResponseDetector` answers from such a table and the frame's ground truth, with no
image: each frame it draws one of the scores measured for the target's condition and height.
With :class:`scenes.geometry_world.GeometryWorld` this gives ``PTZSurrogate-v0``, on which a
DQN trains at the paper's budget in minutes.

What the table does not hold, the stand-in assumes: a score does not depend on where the
target is in the frame, only on its box height; a target cut by the frame edge is seen as its
measured height bin while at least ``min_visible`` of it is in view, and not at all below;
frames are independent draws (the real detector's misses come in runs); decoys and
background boxes are never reported.
"""
from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from scenes.atmosphere import lighting_name

from .base import VEHICLE, Detections, Detector

__all__ = ["HEIGHT_BINS_PX", "LIGHTING_HOURS", "response_table_path", "bin_index", "ResponseTable", "ResponseDetector", "measure_response"]

HEIGHT_BINS_PX = (0, 8, 12, 16, 20, 24, 28, 34, 42, 52, 64, 80, 100, 130, 170, 10_000)
"""box-height bin edges (pixels)"""

LIGHTING_HOURS = {"day": (8.5, 16.0), "dusk": (17.4, 18.35), "night": (20.0, 28.0)}
"""the hours each lighting is measured at (the premise suite's)"""


def response_table_path(detector: str) -> Path:
    """Where the measured response of a registered detector is kept (``PTZSurrogate-v0`` reads it)."""
    from .registry import WEIGHTS_DIR

    return Path(WEIGHTS_DIR) / f"{detector}.response.json"


def bin_index(bins, height_px: float) -> int:
    """The bin of ``bins`` (edges) that holds ``height_px``; the end bins take what lies beyond them."""
    return int(np.clip(np.searchsorted(bins, height_px, side="right") - 1, 0, len(bins) - 2))


@dataclass
class ResponseTable:
    """Measured best-vehicle scores per ``"lighting, weather"`` condition and box-height bin."""

    detector: str
    detector_version: str
    scores: dict[str, list[list[float]]]
    """condition -> one list of scores per bin of :data:`HEIGHT_BINS_PX` (0 where nothing was detected)"""
    command: str = ""
    seed: int = 0
    bins: tuple[int, ...] = HEIGHT_BINS_PX

    def samples(self, condition: str, height_px: float) -> list[float]:
        """The scores measured nearest to ``height_px`` in ``condition`` (the nearest bin that has any)."""
        if condition not in self.scores:
            raise KeyError(f"no measured response for condition {condition!r}; measured: {', '.join(sorted(self.scores))}")
        per_bin = self.scores[condition]
        i = bin_index(self.bins, height_px)
        for d in range(len(per_bin)):  # nearest non-empty bin, the smaller one first
            for j in (i - d, i + d):
                if 0 <= j < len(per_bin) and per_bin[j]:
                    return per_bin[j]
        return [0.0]

    def save(self, path: Path | str) -> Path:
        path = Path(path)
        tmp = path.with_suffix(path.suffix + ".tmp")
        tmp.write_text(json.dumps({"detector": self.detector, "detector_version": self.detector_version,
                                   "command": self.command, "seed": self.seed, "bins": list(self.bins),
                                   "scores": {k: [[round(s, 4) for s in b] for b in v] for k, v in self.scores.items()}},
                                  indent=1))
        tmp.replace(path)
        return path

    @classmethod
    def load(cls, path: Path | str) -> "ResponseTable":
        d = json.loads(Path(path).read_text())
        return cls(d["detector"], d["detector_version"], d["scores"], d.get("command", ""), d.get("seed", 0), tuple(d["bins"]))


class ResponseDetector(Detector):
    """Answers from a :class:`ResponseTable` and the ground truth of ``world``'s last frame.

    :param world: anything with a ``frame`` (the last :class:`scenes.world.Frame` it gave) and a
        ``spec`` (its scenario): :class:`scenes.geometry_world.GeometryWorld`.
    :param table: the measured response.
    :param min_visible: a target with less of its outline in view is not detected.
    """

    name = "response"

    def __init__(self, world, table: ResponseTable, min_visible: float = 0.5):
        super().__init__(conf=0.0)
        self.world, self.table, self.min_visible = world, table, min_visible

    def _detect_batch(self, frames: list[np.ndarray]) -> list[Detections]:
        return [self._detect_current() for _ in frames]

    def _detect_current(self) -> Detections:
        world = self.world
        target = world.frame.target if world.frame is not None else None
        if target is None or target.visible_fraction < self.min_visible:
            return Detections()
        spec = world.spec
        condition = f"{lighting_name(world.hour, spec.weather)}, {spec.weather_name or 'clear'}"
        x0, y0, x1, y1 = target.box
        rng = np.random.default_rng([spec.seed, world.frame_index, 7])  # the same episode draws the same scores
        score = float(rng.choice(self.table.samples(condition, y1 - y0)))
        if score <= 0.0:
            return Detections()
        return Detections(np.array([target.box], np.float32), np.array([score], np.float32), np.array([VEHICLE]))


def measure_response(detector: str, n: int = 80, n_far: int = 80, zoom_max: float = 3.0,
                     weathers=("clear", "overcast", "fog", "rain", "snow"), lightings=tuple(LIGHTING_HOURS), seed: int = 0,
                     world=None) -> ResponseTable:
    """Measure a registered detector's score for the target against its box height, per lighting x weather.

    The views are :func:`detectors.curves.condition_matches`': a static target, the camera centred
    on it, zoom log-uniform from 1. ``n`` views per condition on any road up to ``zoom_max`` (3
    puts most views at the heights the policies act at: about 11-27 px on the far road at zoom 1,
    150 px on the near one at 3), then ``n_far`` on the far road up to zoom 2, where the score
    turns from unsure to sure (12-40 px) and a policy has to decide whether to zoom.
    """
    from scenes.world import World

    from .curves import Condition, condition_matches
    from .registry import detector_version, make_detector

    conditions = [Condition(f"{lighting}, {weather}", LIGHTING_HOURS[lighting], weather) for lighting in lightings for weather in weathers]
    dets, world = {detector: make_detector(detector)}, world or World()
    scores: dict[str, list[list[float]]] = {c.name: [[] for _ in range(len(HEIGHT_BINS_PX) - 1)] for c in conditions}
    for views, zmax, routes, offset in ((n, zoom_max, ("near", "medium", "far"), 0), (n_far, 2.0, ("far",), 1)):
        if views == 0:
            continue
        matches = condition_matches(dets, views, seed + offset * 1_000_003, conditions, world, zmax, routes)
        for cond, per_det in matches.items():
            for _, height, conf in per_det[detector]:
                scores[cond][bin_index(HEIGHT_BINS_PX, height)].append(conf)
    return ResponseTable(detector, detector_version(detector), scores, seed=seed)
