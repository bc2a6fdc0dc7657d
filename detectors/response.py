"""A detector's measured response, and a stand-in detector that answers with it.

:func:`measure_response` renders the target centred at a range of zooms on every road, in each
lighting x weather condition, runs a real detector on each frame and keeps its best vehicle
score (0 when it finds none) per condition and box-height bin: a :class:`ResponseTable`.
:class:`ResponseDetector` answers from such a table and the frame's ground truth, with no
image: each frame it draws one of the scores measured for the target's condition and height.
With :class:`scenes.geometry_world.GeometryWorld` this gives ``PTZSurrogate-v0``, on which a
DQN trains at the paper's budget in minutes.

A target cut by the frame edge (less than :data:`FULL_VIEW` of it in view: the camera aimed
off it, or zoomed in past the frame on a near car) draws from the scores measured on cut
targets of its condition and visible fraction (:data:`CUT_BINS`; tables measured without cut
views treat it by its height while ``min_visible`` of it is in view, and miss it below).

What the table does not hold, the stand-in assumes: a whole target's score does not depend on
where it is in the frame, only on its box height; a cut target's, only on how much of it is
in view; decoys and background boxes are never reported.

How a frame's score is drawn (``draws``): ``"persistent"`` (the default) gives each episode's
target one quantile of the measured scores, drawn once, and each frame takes the scores of the
target's current bin at that quantile, moved by a little noise (``frame_jitter``, in quantile
units). It models what the rendered world shows: a view hardly changes its score from one
frame to the next (mean |change| 0.01-0.03 between YOLOv8n frames at a fixed zoom, against a
spread of 0.36 between episodes), so a car the detector is unsure of stays unsure until the
camera changes the view, and misses come in runs. The quantile is kept across bins: a car
that is hard at 16 px is taken to be as hard, relatively, at 30 px. ``"independent"`` draws
any measured score of the bin each frame, as the first surrogate did: an unsure car then
passes 0.9 now and then by chance, so waiting pays where on ``PTZ-v0`` it does not.
"""
from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from scenes.atmosphere import lighting_name

from .base import VEHICLE, Detections, Detector

__all__ = ["HEIGHT_BINS_PX", "CUT_BINS", "FULL_VIEW", "LIGHTING_HOURS", "DRAWS", "FRAME_JITTER", "frame_to_frame_change", "response_table_path", "bin_index", "ResponseTable", "ResponseDetector", "measure_response", "plot_response"]

HEIGHT_BINS_PX = (0, 8, 12, 16, 20, 24, 28, 34, 42, 52, 64, 80, 100, 130, 170, 10_000)
"""box-height bin edges (pixels)"""

FULL_VIEW = 0.9
"""a target with at least this share of its outline in the frame is scored by its height"""

CUT_BINS = (0.0, 0.25, 0.5, 0.75, FULL_VIEW)
"""visible-fraction bin edges for targets cut by the frame edge"""

DRAWS = ("persistent", "independent")
"""how :class:`ResponseDetector` draws a frame's score (the first is the default; see the module docstring)"""

FRAME_JITTER = 0.05
"""frame-to-frame noise of a persistent draw, in quantile units: over the shipped YOLOv8n table's
bins it moves the score by 0.015 a frame on average (:func:`frame_to_frame_change`), as much as
YOLOv8n's score moves between rendered frames while ``servo`` or ``oracle`` pans or tilts at a
fixed zoom (0.014-0.015 in the paper run's distance suite; 0.011 holding still). Independent
draws move it by 0.08."""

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
    cut_scores: dict[str, list[list[float]]] = field(default_factory=dict)
    """condition -> one list of scores per bin of :data:`CUT_BINS`, for targets cut by the frame edge
    (empty in a table measured without cut views)"""

    def samples(self, condition: str, height_px: float, visible: float = 1.0) -> list[float]:
        """The scores measured nearest to ``height_px`` in ``condition`` (the nearest bin that has any),
        or, for a target cut by the frame edge (``visible`` < :data:`FULL_VIEW`), nearest to its visible fraction."""
        if condition not in self.scores:
            raise KeyError(f"no measured response for condition {condition!r}; measured: {', '.join(sorted(self.scores))}")
        if visible < FULL_VIEW and self.cut_scores.get(condition):
            return _nearest_measured(self.cut_scores[condition], bin_index(CUT_BINS, visible))
        return _nearest_measured(self.scores[condition], bin_index(self.bins, height_px))

    def save(self, path: Path | str) -> Path:
        path = Path(path)
        tmp = path.with_suffix(path.suffix + ".tmp")
        tmp.write_text(json.dumps({"detector": self.detector, "detector_version": self.detector_version,
                                   "command": self.command, "seed": self.seed, "bins": list(self.bins),
                                   "scores": _rounded(self.scores), "cut_bins": list(CUT_BINS),
                                   "cut_scores": _rounded(self.cut_scores)}, indent=1))
        tmp.replace(path)
        return path

    @classmethod
    def load(cls, path: Path | str) -> "ResponseTable":
        d = json.loads(Path(path).read_text())
        if d.get("cut_scores") and tuple(d["cut_bins"]) != CUT_BINS:
            raise ValueError(f"{path}: measured with cut bins {d['cut_bins']}, not {list(CUT_BINS)}; measure it again")
        return cls(d["detector"], d["detector_version"], d["scores"], d.get("command", ""), d.get("seed", 0), tuple(d["bins"]),
                   d.get("cut_scores", {}))


def _nearest_measured(per_bin: list[list[float]], i: int) -> list[float]:
    """The scores of bin ``i``, or of the nearest bin that has any (the smaller one first); ``[0.0]`` if none has."""
    for d in range(len(per_bin)):
        for j in (i - d, i + d):
            if 0 <= j < len(per_bin) and per_bin[j]:
                return per_bin[j]
    return [0.0]


def _rounded(scores: dict[str, list[list[float]]]) -> dict[str, list[list[float]]]:
    return {k: [[round(s, 4) for s in b] for b in v] for k, v in scores.items()}


class ResponseDetector(Detector):
    """Answers from a :class:`ResponseTable` and the ground truth of ``world``'s last frame.

    :param world: anything with a ``frame`` (the last :class:`scenes.world.Frame` it gave) and a
        ``spec`` (its scenario): :class:`scenes.geometry_world.GeometryWorld`.
    :param table: the measured response.
    :param min_visible: with a table measured without cut views, a target with less of its outline
        in view is not detected (a table with them says how often a cut target is).
    :param draws: one of :data:`DRAWS`: ``"persistent"`` (a quantile kept for the episode) or
        ``"independent"`` (a fresh draw each frame); see the module docstring.
    :param frame_jitter: the frame-to-frame noise of a persistent draw (quantile units).
    """

    name = "response"

    def __init__(self, world, table: ResponseTable, min_visible: float = 0.5, draws: str = DRAWS[0],
                 frame_jitter: float = FRAME_JITTER):
        if draws not in DRAWS:
            raise ValueError(f"draws must be one of {', '.join(DRAWS)}, not {draws!r}")
        super().__init__(conf=0.0)
        self.world, self.table, self.min_visible = world, table, min_visible
        self.draws, self.frame_jitter = draws, frame_jitter
        self._ranked: dict[int, list[float]] = {}  # a bin's scores sorted, by id of the table's list
        self._quantile: tuple[int, float] | None = None  # (episode seed, its target's quantile)

    def _detect_batch(self, frames: list[np.ndarray]) -> list[Detections]:
        return [self._detect_current() for _ in frames]

    def _detect_current(self) -> Detections:
        world = self.world
        target = world.frame.target if world.frame is not None else None
        if target is None or (not self.table.cut_scores and target.visible_fraction < self.min_visible):
            return Detections()
        spec = world.spec
        condition = f"{lighting_name(world.hour, spec.weather)}, {spec.weather_name or 'clear'}"
        x0, y0, x1, y1 = target.box
        samples = self.table.samples(condition, y1 - y0, target.visible_fraction)
        rng = np.random.default_rng([spec.seed, world.frame_index, 7])  # the same episode draws the same scores
        if self.draws == "independent":
            score = float(rng.choice(samples))
        else:
            if self._quantile is None or self._quantile[0] != spec.seed:  # the episode's target, once
                self._quantile = (spec.seed, np.random.default_rng([spec.seed, 11]).uniform())
            q = float(np.clip(self._quantile[1] + self.frame_jitter * rng.standard_normal(), 0.0, 1.0))
            if id(samples) not in self._ranked:
                self._ranked[id(samples)] = sorted(samples)
            ranked = self._ranked[id(samples)]
            score = float(ranked[int(round(q * (len(ranked) - 1)))])
        if score <= 0.0:
            return Detections()
        return Detections(np.array([target.box], np.float32), np.array([score], np.float32), np.array([VEHICLE]))


def frame_to_frame_change(table: ResponseTable, draws: str = DRAWS[0], frame_jitter: float = FRAME_JITTER,
                          pairs: int = 200, seed: int = 0) -> float:
    """The mean |score change| between two consecutive frames of one view, over every whole-target bin
    of ``table`` with 3 or more scores (each bin weighted alike): how jumpy a stand-in's scores are."""
    rng = np.random.default_rng(seed)
    changes = []
    for per_bin in table.scores.values():
        for scores in per_bin:
            if len(scores) < 3:
                continue
            ranked = np.sort(scores)
            for _ in range(pairs):
                if draws == "independent":
                    a, b = rng.choice(ranked, 2)
                else:
                    q = np.clip(rng.uniform() + frame_jitter * rng.standard_normal(2), 0.0, 1.0)
                    a, b = ranked[np.round(q * (len(ranked) - 1)).astype(int)]
                changes.append(abs(a - b))
    return float(np.mean(changes))


def measure_response(detector: str, n: int = 80, n_far: int = 80, zoom_max: float = 3.0, n_cut: int = 80,
                     aim_offset: float = 0.6, weathers=("clear", "overcast", "fog", "rain", "snow"),
                     lightings=tuple(LIGHTING_HOURS), seed: int = 0, world=None) -> ResponseTable:
    """Measure a registered detector's score for the target against its box height, per lighting x weather.

    The views are :func:`detectors.curves.condition_matches`': a static target, the camera centred
    on it, zoom log-uniform from 1. ``n`` views per condition on any road up to ``zoom_max`` (3
    puts most views at the heights the policies act at: about 11-27 px on the far road at zoom 1,
    150 px on the near one at 3), then ``n_far`` on the far road up to zoom 2, where the score
    turns from unsure to sure (12-40 px) and a policy has to decide whether to zoom, and ``n_cut``
    on any road at any zoom with the camera aimed off the target by up to ``aim_offset`` of the
    field of view: targets cut by the frame edge, and near cars zoomed past the frame (those
    still :data:`FULL_VIEW` in view join the height bins).
    """
    from scenes.world import World

    from .curves import Condition, condition_matches
    from .registry import detector_version, make_detector

    conditions = [Condition(f"{lighting}, {weather}", LIGHTING_HOURS[lighting], weather) for lighting in lightings for weather in weathers]
    dets, world = {detector: make_detector(detector)}, world or World()
    scores: dict[str, list[list[float]]] = {c.name: [[] for _ in range(len(HEIGHT_BINS_PX) - 1)] for c in conditions}
    cut: dict[str, list[list[float]]] = {c.name: [[] for _ in range(len(CUT_BINS) - 1)] for c in conditions}
    passes = ((n, zoom_max, ("near", "medium", "far"), 0.0, 0), (n_far, 2.0, ("far",), 0.0, 1),
              (n_cut, None, ("near", "medium", "far"), aim_offset, 2))
    for views, zmax, routes, off, offset in passes:
        if views == 0:
            continue
        matches = condition_matches(dets, views, seed + offset * 1_000_003, conditions, world, zmax, routes,
                                    aim_offset=off, min_visible=0.5 if off == 0 else 0.01)
        for cond, per_det in matches.items():
            for _, height, conf, visible in per_det[detector]:
                if visible >= FULL_VIEW:
                    scores[cond][bin_index(HEIGHT_BINS_PX, height)].append(conf)
                else:
                    cut[cond][bin_index(CUT_BINS, visible)].append(conf)
    return ResponseTable(detector, detector_version(detector), scores, seed=seed, cut_scores=cut if n_cut else {})


def plot_response(table: ResponseTable, out: Path | str) -> Path:
    """Mean measured score against box height (whole targets) and against the visible fraction (cut
    targets), one line per condition: what the stand-in draws from."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from .evaluate import save_figure

    fig, (by_height, by_cut) = plt.subplots(1, 2, figsize=(10.5, 4.2), dpi=100, gridspec_kw={"width_ratios": [3, 2]})
    colours = {"clear": "tab:blue", "overcast": "tab:gray", "fog": "tab:orange", "rain": "tab:green", "snow": "tab:purple"}
    styles = {"day": "-", "dusk": "--", "night": ":"}
    mids = [np.sqrt(max(lo, 4) * hi) for lo, hi in zip(table.bins[:-2], table.bins[1:-1])] + [table.bins[-2] * 1.3]
    cut_mids = [(lo + hi) / 2 for lo, hi in zip(CUT_BINS[:-1], CUT_BINS[1:])]
    for condition, per_bin in table.scores.items():
        lighting, weather = condition.split(", ")
        style = dict(color=colours.get(weather, "k"), linestyle=styles.get(lighting, "-"), marker=".")
        xs = [m for m, b in zip(mids, per_bin) if b]
        by_height.plot(xs, [np.mean(b) for b in per_bin if b], label=condition, **style)
        cut = table.cut_scores.get(condition, [])
        if any(cut):
            by_cut.plot([m for m, b in zip(cut_mids, cut) if b], [np.mean(b) for b in cut if b], **style)
    by_height.set_xscale("log")
    ticks = [8, 16, 32, 64, 128, 256]
    by_height.set_xticks(ticks, [str(t) for t in ticks])
    by_height.set(xlabel="box height (px), target whole in view", ylabel="mean best vehicle score (0: missed)", ylim=(0, 1.02),
                  title=f"{table.detector} {table.detector_version}")
    by_height.legend(fontsize=6, ncol=3, loc="lower right")
    by_cut.set(xlabel="share of the target in view (cut by the frame edge)", ylim=(0, 1.02), xlim=(0, FULL_VIEW),
               title="targets cut by the frame edge")
    for ax in (by_height, by_cut):
        ax.grid(alpha=0.3)
    return save_figure(fig, out)
