"""Confidence against target size, per lighting and weather condition.

The training cards hold one curve per detector, from the validation split
(every condition mixed). :func:`condition_curves` renders views of its own,
with the camera centred on the target at a spread of zooms, one set per
condition, so the curves say where night or fog is what limits a detector
rather than the target's size.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from tqdm import tqdm

from scenes.camera import look_at_angles
from scenes.routes import route_for
from scenes.spec import CameraSpec, random_scenario

from .base import VEHICLE
from .evaluate import _iou, confidence_by_height, save_figure

__all__ = ["Condition", "CONDITIONS", "condition_curves", "condition_matches", "plot_condition_curves", "background_views", "iter_background_views",
           "BACKGROUND_COUNT_STREAM", "background_false_positives",
           "false_positive_sheet"]


@dataclass(frozen=True)
class Condition:
    """One lighting and weather condition the curves are measured in."""

    name: str
    hours: tuple[float, float]
    """time of day drawn from (uniform; past 24 wraps to the next morning)"""
    weather: str
    """weather preset"""


CONDITIONS = (
    Condition("day, clear", (8.5, 16.0), "clear"),
    Condition("day, overcast", (8.5, 16.0), "overcast"),
    Condition("day, rain", (8.5, 16.0), "rain"),
    Condition("day, fog", (8.5, 16.0), "fog"),
    Condition("day, snow", (8.5, 16.0), "snow"),
    Condition("dusk, clear", (17.4, 18.35), "clear"),
    Condition("night, clear", (20.0, 28.0), "clear"),
)


def _views(cond: Condition, index: int, n: int, seed: int, camera: CameraSpec, zoom_max: float | None = None,
           routes=("near", "medium", "far"), aim_offset: float = 0.0):
    """Scenarios with the camera aimed at a static target on one of ``routes``, zoom log-uniform from
    1 to ``zoom_max`` (default: the camera's longest): centred, or with ``aim_offset`` > 0 aimed off
    it by up to that fraction of the field of view in a random direction (targets cut by the frame edge)."""
    for i in range(n):
        rng = np.random.default_rng([seed, index, i])
        zoom = float(math.exp(rng.uniform(0.0, math.log(zoom_max or camera.zoom_max))))
        spec = random_scenario(rng, hours=cond.hours, weathers=(cond.weather,), routes=routes,
                               camera=camera, initial_zoom=zoom)
        x, y, _ = route_for(spec).pose(0.0)
        pan, tilt = look_at_angles([*camera.mount_xy_m, camera.mount_height_m], [x, y, 0.8])
        if aim_offset > 0:  # drawn after the scene, so the centred views stay what they were
            r, angle = rng.uniform(0.0, aim_offset), rng.uniform(0.0, 2 * math.pi)
            pan += r * camera.hfov_deg(zoom) * math.cos(angle)
            tilt += r * camera.hfov_deg(zoom) * camera.height / camera.width * math.sin(angle)
        yield spec.model_copy(update={"initial_pan_deg": pan, "initial_tilt_deg": tilt})


def condition_curves(detectors: dict, n: int = 40, seed: int = 0, conditions=CONDITIONS, world=None) -> dict:
    """Confidence-by-height rows (as in the cards) for every condition and detector.

    :param detectors: name -> :class:`~detectors.base.Detector`.
    :param n: views per condition (shared by all detectors).
    :returns: ``{condition name: {detector name: [{"lo", "hi", "n", "mean", "median"}, ...]}}``; a target
        with no vehicle box overlapping it (IoU >= 0.3) counts as confidence 0.
    """
    matches = condition_matches(detectors, n, seed, conditions, world)
    return {cond: {name: confidence_by_height(m) for name, m in per_det.items()} for cond, per_det in matches.items()}


def condition_matches(detectors: dict, n: int = 40, seed: int = 0, conditions=CONDITIONS, world=None,
                      zoom_max: float | None = None, routes=("near", "medium", "far"), aim_offset: float = 0.0,
                      min_visible: float = 0.5) -> dict:
    """Each view's target height and the detector's confidence in it, per condition and detector.

    :param zoom_max: views are zoomed log-uniformly from 1 to this (default: the camera's longest).
    :param routes: the roads the target is parked on (one drawn per view).
    :param aim_offset: aim off the target by up to this fraction of the field of view (0: centred).
    :param min_visible: views showing less of the target than this are left out.
    :returns: ``{condition name: {detector name: [(VEHICLE, box height px, confidence, visible fraction), ...]}}``;
        confidence 0 where no vehicle box overlaps the target (IoU >= 0.3).
    """
    from scenes.world import World

    camera = CameraSpec()
    world = world or World(camera)
    out = {}
    for ci, cond in enumerate(conditions):
        frames = []
        for spec in tqdm(_views(cond, ci, n, seed, camera, zoom_max, routes, aim_offset), total=n, desc=cond.name, unit="view"):
            frame = world.initialize(spec)
            if frame.target is not None and frame.target.visible_fraction >= min_visible:
                frames.append(frame)
        out[cond.name] = {}
        for name, det in detectors.items():
            matches = []
            for frame, dets in zip(frames, det.detect_batch([f.rgb for f in frames])):
                box = np.array([frame.target.box], np.float32)
                v = dets.of_class(VEHICLE)
                ious = _iou(box, v.boxes)[0] if len(v) else np.zeros(0)
                conf = float(v.scores[ious >= 0.3].max()) if (ious >= 0.3).any() else 0.0
                matches.append((VEHICLE, float(box[0, 3] - box[0, 1]), conf, float(frame.target.visible_fraction)))
            out[cond.name][name] = matches
    return out


#: the random stream :func:`background_views` draws the counted views from; hard-negative mining
#: (:mod:`detectors.dataset`) draws from another, so a detector is never counted on views it trained on
BACKGROUND_COUNT_STREAM = 99


def background_views(n: int = 200, seed: int = 0, world=None, stream: int = BACKGROUND_COUNT_STREAM) -> list[tuple]:
    """Background-only views: the camera turned away from the target (1.5-8 fields of view), any time of
    day, weather and zoom; a view in which any object is still visible is dropped.

    :param stream: which random stream of ``seed`` the views come from.
    :returns: ``[(scenario, rgb frame), ...]`` (fewer than ``n`` where views were dropped)
    """
    return list(iter_background_views(n, seed, world, stream))


def iter_background_views(n: int, seed: int = 0, world=None, stream: int = BACKGROUND_COUNT_STREAM):
    """:func:`background_views` one ``(scenario, rgb frame)`` at a time, for more views than fit in memory."""
    from scenes.world import World

    camera = CameraSpec()
    world = world or World(camera)
    for i in tqdm(range(n), desc="background views", unit="view"):
        rng = np.random.default_rng([seed, stream, i])
        zoom = float(math.exp(rng.uniform(0.0, math.log(camera.zoom_max))))
        spec = random_scenario(rng, camera=camera, initial_zoom=zoom)
        hfov = camera.hfov_deg(zoom)
        x, y, _ = route_for(spec).pose(0.0)
        pan, _ = look_at_angles([*camera.mount_xy_m, camera.mount_height_m], [x, y, 0.8])
        away = rng.choice([-1, 1]) * rng.uniform(1.5, 8.0) * hfov
        spec = spec.model_copy(update={"initial_pan_deg": pan + away, "initial_tilt_deg": float(rng.uniform(-10, 8))})
        frame = world.initialize(spec)
        if not any(o.visible_fraction > 0 for o in frame.objects):
            yield spec, frame.rgb


def background_false_positives(detectors: dict, n: int = 200, seed: int = 0, score: float = 0.5, world=None,
                               sheet_dir: Path | str | None = None) -> dict:
    """Share of background-only views (sky, buildings, trees, road; no vehicle or decoy in view) in which
    a detector puts a ``vehicle`` box of ``score`` or more, any time of day and weather.

    :param sheet_dir: where given, write ``NAME_false_positives.png`` there for each detector with a hit:
        the views it fired on, its best vehicle box drawn, with score, hour and zoom.
    :returns: ``{detector name: {"views": n, "with_vehicle_box": k, "rate": k / n, "hits": [...]}}``,
        each hit ``{"view", "score", "box", "hour", "zoom"}``
    """
    views = background_views(n, seed, world)
    frames = [rgb for _, rgb in views]
    out = {}
    for name, det in detectors.items():
        hits = []
        for k, d in enumerate(det.detect_batch(frames)):
            v = d.of_class(VEHICLE)
            if len(v) and v.scores.max() >= score:
                j = int(np.argmax(v.scores))
                spec = views[k][0]
                hits.append({"view": k, "score": round(float(v.scores[j]), 3), "box": [round(float(c), 1) for c in v.boxes[j]],
                             "hour": spec.hour, "zoom": round(spec.initial_zoom, 2)})
        out[name] = {"views": len(frames), "with_vehicle_box": len(hits), "rate": len(hits) / max(len(frames), 1), "hits": hits}
        if sheet_dir is not None and hits:
            false_positive_sheet(frames, hits, Path(sheet_dir) / f"{name}_false_positives.png")
    return out


def false_positive_sheet(frames: list, hits: list[dict], out: Path | str, columns: int = 4) -> Path:
    """A contact sheet of the background views a detector fired on (:func:`background_false_positives`'s hits)."""
    import cv2

    tiles = []
    for h in hits:
        img = np.array(frames[h["view"]][..., :3])  # a copy: the frames are shared by every detector's sheet
        x0, y0, x1, y1 = (int(round(c)) for c in h["box"])
        cv2.rectangle(img, (x0, y0), (x1, y1), (255, 0, 0), 2)
        label = f"vehicle {h['score']:.2f}, hour {h['hour']:.1f}, zoom {h['zoom']:.1f}"
        (w, h_txt), _ = cv2.getTextSize(label, cv2.FONT_HERSHEY_SIMPLEX, 0.42, 1)
        cv2.rectangle(img, (0, 0), (w + 8, h_txt + 8), (0, 0, 0), -1)  # a dark band: readable on snow and sky
        cv2.putText(img, label, (4, h_txt + 3), cv2.FONT_HERSHEY_SIMPLEX, 0.42, (255, 255, 0), 1, cv2.LINE_AA)
        tiles.append(img)
    while len(tiles) % columns:
        tiles.append(np.zeros_like(tiles[0]))
    sheet = np.vstack([np.hstack(tiles[i:i + columns]) for i in range(0, len(tiles), columns)])
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    cv2.imwrite(str(out), cv2.cvtColor(sheet, cv2.COLOR_RGB2BGR))
    return out


def plot_condition_curves(curves: dict, out: Path | str) -> Path:
    """One panel per detector, one line per condition: median confidence against box height."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    dets = list(next(iter(curves.values())))
    fig, axes = plt.subplots(1, len(dets), figsize=(4.6 * len(dets), 3.8), dpi=110, squeeze=False, sharey=True)
    for ax, det in zip(axes[0], dets):
        for cond, by_det in curves.items():
            rows = [r for r in by_det[det] if r["n"]]
            xs = [math.sqrt(r["lo"] * r["hi"]) if r["lo"] else r["hi"] / 2 for r in rows]
            ax.plot(xs, [r["median"] for r in rows], marker="o", ms=3, lw=1.2, label=cond,
                    ls="--" if cond.startswith(("dusk", "night")) else "-")
        ax.axhline(0.9, color="k", lw=0.7, ls=":")
        ax.set_xscale("log")
        ax.set_xticks([8, 16, 32, 64, 128, 256], ["8", "16", "32", "64", "128", "256"])
        ax.minorticks_off()
        ax.set_xlabel("target box height (pixels, log scale)")
        ax.set_title(det, fontsize=10)
        ax.grid(alpha=0.3)
    axes[0][0].set_ylabel("median 'vehicle' confidence")
    axes[0][0].set_ylim(0, 1.02)
    axes[0][-1].legend(fontsize=7, loc="lower right")
    fig.suptitle("Confidence against size, per condition (camera centred on the target; dotted: the 0.9 success level)", fontsize=10)
    return save_figure(fig, out)
