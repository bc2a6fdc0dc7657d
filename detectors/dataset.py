"""Render a labelled detection data set from :mod:`scenes`.

Random time of day, weather, vehicle type, decoys, distance and zoom; boxes
from the segmentation picture. Written in the YOLO layout
(``images/{train,val}``, ``labels/{train,val}``, ``data.yaml``) plus COCO
json for each split, so ultralytics and torchvision train from the same files.

Hard-negative mining (``hard_negatives_of``): background-only views that a given
detector puts a vehicle box on are added to the training split with no labels,
so a fine-tune sees exactly the sky, facades and dark frames that model takes
for cars, rather than more random background views (which dilute the small
cars the premise needs).

Merging (:func:`merge_datasets`): several rendered sets become one, so a
fine-tune sees a new set's scenes without losing the hard negatives an
earlier set mined against an earlier model.
"""

from __future__ import annotations

import functools
import itertools
import json
import math
import os
import shutil
from dataclasses import asdict, dataclass
from pathlib import Path

import cv2
import numpy as np
from tqdm import tqdm

from scenes.camera import look_at_angles
from scenes.spec import DECOY_TYPES, ROUTE_DISTANCES_M, CameraSpec, DecoySpec, ScenarioSpec, random_scenario
from scenes.vehicles import build_model
from scenes.world import Frame, World

from .base import CLASS_NAMES, VEHICLE, Detector, DetectorError

__all__ = ["DatasetConfig", "render_dataset", "merge_datasets", "labels_of", "mine_hard_negatives", "HARD_NEGATIVE_STREAM"]

#: the random stream hard negatives are mined from: not :data:`detectors.curves.BACKGROUND_COUNT_STREAM`,
#: so the views ``harness detectors false-positives`` counts stay unseen by a model trained on them
HARD_NEGATIVE_STREAM = 98


@dataclass
class DatasetConfig:
    """What to render."""

    out: str = "runs/datasets/synth"
    """folder to write (replaced if it exists)"""
    train: int = 2000
    """training images"""
    val: int = 300
    """validation images"""
    seed: int = 0
    """drives every scenario; train and val use disjoint streams of it"""
    width: int = 320
    height: int = 240
    zoom_max: float = 6.0
    """zoom is drawn log-uniform from 1 to this: far targets at zoom 1 (~15 px tall) to near ones filling the frame"""
    decoy_prob: float = 0.6
    """chance that a scene has a decoy"""
    aim_at_decoy_prob: float = 0.35
    """chance that the camera looks at the decoy instead of the vehicle"""
    min_box_px: float = 3.0
    """objects whose box is shorter than this are not labelled"""
    background_prob: float = 0.15
    """chance that the camera looks away from every target (sky, buildings, empty road): hard negatives"""
    decoy_beside_prob: float = 0.0
    """chance that a parked target has a decoy on its own road a few metres along, both in view: a real
    car's side beside the printed cut-out of one, which a detector that sees them apart confuses"""
    through_trees_prob: float = 0.0
    """chance that a target view on the near or medium road (parked or driving) is placed so that the line of
    sight from the mast to the vehicle passes a tree: its trunk or canopy crosses the car, as when a driving
    car passes the roadside trees"""
    hard_negatives_of: str = ""
    """a detector entry (e.g. ``frcnn-onnx``) whose false alarms join the training split as images with no
    labels: background-only views it puts a vehicle box on; ``""`` mines none"""
    hard_negatives_weights: str = ""
    """weights for ``hard_negatives_of`` (a candidate not yet shipped); ``""``: the entry's own"""
    hard_negative_views: int = 3000
    """background-only views rendered to mine from (drawn from :data:`HARD_NEGATIVE_STREAM` of ``seed``)"""
    hard_negative_score: float = 0.3
    """a view is kept when the detector's surest vehicle box on it scores this or more; below the 0.5 that
    ``false-positives`` counts, so near misses are trained away too"""


def labels_of(
    frame: Frame, min_box_px: float = 3.0, min_visible: float = 0.25, min_transmittance: float = 0.08
) -> list[tuple[int, tuple[float, float, float, float]]]:
    """(class id, xyxy box) for every object a person could see in the frame.

    Tiny, fog-hidden and mostly hidden objects (behind a tree, past the frame edge: under
    ``min_visible`` of them in view) are left unlabelled.
    """
    out = []
    for o in frame.objects:
        too_small = o.box[3] - o.box[1] < min_box_px
        if too_small or o.visible_fraction < min_visible or o.transmittance < min_transmittance:
            continue
        out.append((CLASS_NAMES.index(o.cls), o.box))
    return out


def _scenario(cfg: DatasetConfig, rng: np.random.Generator, cam: CameraSpec, trees: np.ndarray | None = None):
    zoom = float(math.exp(rng.uniform(0.0, math.log(cfg.zoom_max))))
    spec = random_scenario(rng, decoy_prob=cfg.decoy_prob, camera=cam, initial_zoom=zoom, aim_offset_frac=0.8)
    if rng.random() < cfg.background_prob:
        away = rng.choice([-1, 1]) * rng.uniform(1.2, 4.0) * cam.base_hfov_deg / zoom
        return spec.model_copy(update={"initial_pan_deg": away + rng.uniform(-30, 30), "initial_tilt_deg": float(rng.uniform(-25, 12))})
    # Drawn only when asked for, so data sets rendered before the knob keep their images.
    if cfg.decoy_beside_prob > 0 and spec.route in ROUTE_DISTANCES_M and rng.random() < cfg.decoy_beside_prob:
        return _decoy_beside(spec, rng, cam)
    if cfg.through_trees_prob > 0 and trees is not None and rng.random() < cfg.through_trees_prob:
        behind = _behind_a_tree(spec, rng, cam, trees)
        if behind is not None:
            return behind
    if spec.decoys and rng.random() < cfg.aim_at_decoy_prob:
        d = spec.decoys[0]
        pan, tilt = look_at_angles([*cam.mount_xy_m, cam.mount_height_m], [ROUTE_DISTANCES_M[d.route] + 1.8, d.along_m, 0.9])
        hfov = cam.hfov_deg(zoom)
        pan += rng.uniform(-0.35, 0.35) * hfov
        tilt += rng.uniform(-0.3, 0.3) * hfov * cam.height / cam.width
        spec = spec.model_copy(update={"initial_pan_deg": pan, "initial_tilt_deg": tilt})
    return spec


@functools.lru_cache(maxsize=None)
def _model_length(name: str) -> float:
    return build_model(name).length


def _decoy_beside(spec: ScenarioSpec, rng: np.random.Generator, cam: CameraSpec) -> ScenarioSpec:
    """``spec`` with a decoy 1.5-5 m clear of the target along its road, the camera aimed between the
    two and zoomed in no further than keeps both in view."""
    kind = str(rng.choice(list(DECOY_TYPES)))
    ends = (_model_length(spec.vehicle_type) + _model_length(kind)) / 2
    gap = (ends + float(rng.uniform(1.5, 5.0))) * float(rng.choice([-1, 1]))
    decoy = DecoySpec(kind=kind, route=spec.route, along_m=spec.along_m + gap)
    distance = ROUTE_DISTANCES_M[spec.route]
    pan, tilt = look_at_angles([*cam.mount_xy_m, cam.mount_height_m], [distance + 0.9, spec.along_m + gap / 2, 0.9])
    pair_deg = math.degrees(math.atan((abs(gap) + ends) / distance))  # both objects, ends included
    zoom_cap = min(cam.zoom_max, max(1.0, 0.75 * cam.base_hfov_deg / pair_deg))
    zoom = float(math.exp(rng.uniform(0.0, math.log(zoom_cap)))) if zoom_cap > 1.0 else 1.0
    hfov = cam.base_hfov_deg / zoom  # small-angle, not hfov_deg(): kept so that seeded data sets render the same
    pan += rng.uniform(-0.1, 0.1) * hfov
    tilt += rng.uniform(-0.2, 0.2) * hfov * cam.height / cam.width
    return spec.model_copy(update={"decoys": [decoy], "initial_pan_deg": pan, "initial_tilt_deg": tilt, "initial_zoom": zoom})


def mine_hard_negatives(detector: Detector, n: int, seed: int, score: float, world: World,
                        batch: int = 32) -> tuple[list[np.ndarray], list[dict]]:
    """Background-only views that ``detector`` puts a vehicle box of ``score`` or more on.

    :param n: views to render (those with an object in sight are dropped, as in ``false-positives``).
    :returns: the frames kept, and for each ``{"score", "hour", "weather", "zoom"}``.
    """
    from .curves import iter_background_views

    frames, found = [], []
    views = iter_background_views(n, seed, world, stream=HARD_NEGATIVE_STREAM)
    while chunk := list(itertools.islice(views, batch)):
        for (spec, rgb), dets in zip(chunk, detector.detect_batch([rgb for _, rgb in chunk])):
            v = dets.of_class(VEHICLE)
            if len(v) and v.scores.max() >= score:
                frames.append(rgb)
                found.append({"score": round(float(v.scores.max()), 3), "hour": round(spec.hour, 2), "weather": spec.weather_name,
                              "zoom": round(spec.initial_zoom, 2)})
    return frames, found


def _mining_detector(cfg: DatasetConfig) -> tuple[Detector | None, dict]:
    """The detector ``cfg`` mines with, built before any rendering so a bad name fails at once."""
    if not cfg.hard_negatives_of:
        if cfg.hard_negatives_weights:
            raise DetectorError("--hard-negatives-weights needs --hard-negatives-of (the detector entry they are for)")
        return None, {}
    from .registry import detector_version, make_detector, weights_fingerprint

    if cfg.hard_negative_views < 1:
        raise DetectorError(f"--hard-negative-views must be 1 or more, not {cfg.hard_negative_views}")
    if cfg.hard_negatives_weights:
        w = Path(cfg.hard_negatives_weights)
        if not w.is_file():
            raise DetectorError(f"--hard-negatives-weights {w}: no such file")
        det = make_detector(cfg.hard_negatives_of, weights=str(w))
        version = weights_fingerprint(w)
    else:
        det = make_detector(cfg.hard_negatives_of)
        version = detector_version(cfg.hard_negatives_of)
    return det, {"detector": cfg.hard_negatives_of, "detector_version": version}


def _behind_a_tree(spec: ScenarioSpec, rng: np.random.Generator, cam: CameraSpec, trees: np.ndarray) -> ScenarioSpec | None:
    """``spec`` with its vehicle moved along its road to where a tree between it and the mast crosses the
    line of sight (anywhere along the car's length), or None when no tree stands between them.

    On the ``drive`` route that is where the car starts, so the first frame shows it passing the tree.
    The far road (and a custom path) is left out: the trees in front of the far road stand among the low
    blocks, which hide the car whole.
    """
    if spec.route not in ("near", "medium", "drive"):
        return None
    road_x = ROUTE_DISTANCES_M["medium" if spec.route == "drive" else spec.route] + 1.8  # the far lane
    mx, my = cam.mount_xy_m
    dx = trees[:, 0] - mx
    between = trees[(dx > 3.0) & (dx < road_x - mx - 3.0)]
    # where each tree's sight line meets the lane, kept on the stretch the routes use
    along = my + (between[:, 1] - my) * (road_x - mx) / (between[:, 0] - mx)
    along = along[np.abs(along) < 150.0]
    if len(along) == 0:
        return None
    y = float(along[rng.integers(len(along))]) + float(rng.uniform(-0.5, 0.5)) * _model_length(spec.vehicle_type)
    # aimed closer than other views (0.8), so that the tree, not the frame edge, is what cuts the car
    return spec.model_copy(update={"along_m": y, "aim_offset_frac": 0.3})


def render_dataset(cfg: DatasetConfig, world: World | None = None, command: str | None = None) -> Path:
    """Render the data set described by ``cfg``; returns the ``data.yaml`` path.

    Nothing at ``cfg.out`` is touched until the whole set is written (it is rendered beside it, then swapped in).

    :param command: the command line that asked for it, recorded in ``dataset.json`` (and so in the
        card of every detector trained on it).
    """
    miner, mined_meta = _mining_detector(cfg)
    out = Path(cfg.out)
    tmp = out.with_name(out.name + ".partial")
    if tmp.exists():
        shutil.rmtree(tmp)
    cam = CameraSpec(width=cfg.width, height=cfg.height, zoom_max=cfg.zoom_max)
    world = world or World(cam)
    trees = world.trees if cfg.through_trees_prob > 0 else None
    stats = {"images": 0, "vehicle": 0, "decoy": 0}
    for split, n, stream in (("train", cfg.train, 0), ("val", cfg.val, 1)):
        (tmp / "images" / split).mkdir(parents=True)
        (tmp / "labels" / split).mkdir(parents=True)
        coco = {"images": [], "annotations": [], "categories": [{"id": i, "name": c} for i, c in enumerate(CLASS_NAMES)]}
        for i in tqdm(range(n), desc=f"rendering {split}", unit="img"):
            rng = np.random.default_rng([cfg.seed, stream, i])
            frame = world.initialize(_scenario(cfg, rng, cam, trees))
            name = f"{split}_{i:06d}"
            cv2.imwrite(str(tmp / "images" / split / f"{name}.jpg"), frame.rgb[..., ::-1], [cv2.IMWRITE_JPEG_QUALITY, 92])
            lines = []
            coco["images"].append({"id": i, "file_name": f"images/{split}/{name}.jpg", "width": cfg.width, "height": cfg.height})
            for cls, (x0, y0, x1, y1) in labels_of(frame, cfg.min_box_px):
                cx, cy = (x0 + x1) / 2 / cfg.width, (y0 + y1) / 2 / cfg.height
                bw, bh = (x1 - x0) / cfg.width, (y1 - y0) / cfg.height
                lines.append(f"{cls} {cx:.6f} {cy:.6f} {bw:.6f} {bh:.6f}")
                coco["annotations"].append(
                    {"id": len(coco["annotations"]), "image_id": i, "category_id": cls, "bbox": [x0, y0, x1 - x0, y1 - y0],
                     "area": (x1 - x0) * (y1 - y0), "iscrowd": 0}
                )
                stats[CLASS_NAMES[cls]] += 1
            (tmp / "labels" / split / f"{name}.txt").write_text("\n".join(lines) + ("\n" if lines else ""))
            stats["images"] += 1
        if split == "train" and miner is not None:
            frames, found = mine_hard_negatives(miner, cfg.hard_negative_views, cfg.seed, cfg.hard_negative_score, world)
            for k, rgb in enumerate(frames):
                name = f"train_hardneg_{k:06d}"
                cv2.imwrite(str(tmp / "images" / split / f"{name}.jpg"), rgb[..., ::-1], [cv2.IMWRITE_JPEG_QUALITY, 92])
                (tmp / "labels" / split / f"{name}.txt").write_text("")
                coco["images"].append({"id": n + k, "file_name": f"images/{split}/{name}.jpg", "width": rgb.shape[1],
                                       "height": rgb.shape[0]})
            stats["images"] += len(frames)
            stats["hard_negatives"] = len(frames)
            mined_meta["views"] = found
        (tmp / f"coco_{split}.json").write_text(json.dumps(coco))
    meta = ({"command": command} if command else {}) | {"config": asdict(cfg), "counts": stats} \
        | ({"hard_negatives": mined_meta} if miner is not None else {})
    return _finish(tmp, out, meta)


def _finish(tmp: Path, out: Path, meta: dict) -> Path:
    """Write ``data.yaml`` and ``dataset.json`` into the finished ``tmp`` and swap it in for ``out``."""
    (tmp / "data.yaml").write_text(
        f"path: {out.resolve()}\ntrain: images/train\nval: images/val\nnames:\n"
        + "".join(f"  {i}: {c}\n" for i, c in enumerate(CLASS_NAMES))
    )
    (tmp / "dataset.json").write_text(json.dumps(meta, indent=2))
    if out.exists():
        shutil.rmtree(out)
    tmp.rename(out)
    return out / "data.yaml"


def _link_or_copy(src: Path, dst: Path) -> None:
    if not src.is_file():
        raise DetectorError(f"{src} is missing: that data set is incomplete (render it again)")
    try:
        os.link(src, dst)  # a hard link: no second copy, and it outlives the source set being rendered again
    except OSError:
        shutil.copy2(src, dst)


def merge_datasets(sources: list[Path], out: Path, command: str | None = None) -> Path:
    """Join rendered data sets into one at ``out``, each split with each split; returns its ``data.yaml``.

    Files are renamed ``SOURCE_NAME_file`` (so two sets' ``train_000000`` stay apart) and the COCO ids
    numbered afresh. ``dataset.json`` keeps every source's own record under ``sources``, sums their
    counts, and gives ``config`` the summed split sizes and the list of seeds. Nothing at ``out`` is
    touched until the whole set is written, and a bad source is refused before anything is.

    :param sources: two or more folders written by :func:`render_dataset` (or by this function).
    """
    out = Path(out)
    sources = [Path(s) for s in sources]
    if len(sources) < 2:
        raise DetectorError(f"merging needs two or more data sets, got {len(sources)}")
    names = [s.name for s in sources]
    if len(set(names)) < len(names):
        raise DetectorError(f"data sets to merge must have distinct folder names (their files are renamed by it): {', '.join(names)}")
    metas = []
    for s in sources:
        missing = [f for f in ("dataset.json", "coco_train.json", "coco_val.json") if not (s / f).is_file()]
        if missing:
            raise DetectorError(f"{s} is not a rendered data set (no {', '.join(missing)}): render one with "
                                f"`harness detectors dataset --out {s}`")
        if s.resolve() == out.resolve():
            raise DetectorError(f"--out {out} is one of the data sets being merged; write the merge to a new folder")
        metas.append(json.loads((s / "dataset.json").read_text()))
    shapes = {(m["config"]["width"], m["config"]["height"]) for m in metas}
    if len(shapes) > 1:
        raise DetectorError("data sets to merge must share one image size, not " + ", ".join(f"{w}x{h}" for w, h in sorted(shapes)))
    tmp = out.with_name(out.name + ".partial")
    if tmp.exists():
        shutil.rmtree(tmp)
    try:
        _merge_splits(sources, tmp)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)  # a source found incomplete half-way leaves nothing behind
        raise
    (width, height), = shapes
    counts = {}
    for m in metas:
        for k, v in m["counts"].items():
            counts[k] = counts.get(k, 0) + v
    config = {"merge_of": [str(s) for s in sources], "train": sum(m["config"]["train"] for m in metas),
              "val": sum(m["config"]["val"] for m in metas), "seed": [m["config"]["seed"] for m in metas],
              "width": width, "height": height}
    meta = ({"command": command} if command else {}) | {"config": config, "counts": counts, "sources": metas}
    return _finish(tmp, out, meta)


def _merge_splits(sources: list[Path], tmp: Path) -> None:
    """Link every image and label of ``sources`` into ``tmp``, renamed by set, with one COCO json per split."""
    for split in ("train", "val"):
        (tmp / "images" / split).mkdir(parents=True)
        (tmp / "labels" / split).mkdir(parents=True)
        coco = {"images": [], "annotations": [], "categories": [{"id": i, "name": c} for i, c in enumerate(CLASS_NAMES)]}
        for s in tqdm(sources, desc=f"merging {split}", unit="set"):
            src = json.loads((s / f"coco_{split}.json").read_text())
            new_id = {}
            for im in src["images"]:
                name = f"{s.name}_{Path(im['file_name']).name}"
                _link_or_copy(s / im["file_name"], tmp / "images" / split / name)
                label = s / "labels" / split / f"{Path(im['file_name']).stem}.txt"
                _link_or_copy(label, tmp / "labels" / split / f"{Path(name).stem}.txt")
                new_id[im["id"]] = len(coco["images"])
                coco["images"].append(im | {"id": new_id[im["id"]], "file_name": f"images/{split}/{name}"})
            for a in src["annotations"]:
                coco["annotations"].append(a | {"id": len(coco["annotations"]), "image_id": new_id[a["image_id"]]})
        (tmp / f"coco_{split}.json").write_text(json.dumps(coco))
