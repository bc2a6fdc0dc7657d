"""How the data set draws its views (the rendering layout is tested in test_training)."""

import json
import shutil

import numpy as np
import pytest

from detectors import registry
from detectors.base import DetectorError, Detections, Detector
from detectors.curves import background_views, iter_background_views
from detectors.dataset import HARD_NEGATIVE_STREAM, DatasetConfig, _scenario, labels_of, merge_datasets, render_dataset
from scenes.spec import CameraSpec


class _WholeFrame(Detector):
    """Says 'vehicle' over the whole frame with one score: a detector that fires on every background view."""

    def __init__(self, score: float):
        super().__init__(0.05, "cpu")
        self.score = score

    def _detect_batch(self, frames):
        h, w = frames[0].shape[:2]
        return [Detections(np.array([[0, 0, w, h]], np.float32), np.array([self.score]), np.array([0])) for _ in frames]


def test_decoy_beside_puts_both_on_one_road_in_view(world):
    cam = CameraSpec()
    cfg = DatasetConfig(decoy_beside_prob=1.0, background_prob=0.0)
    seen = 0
    for i in range(12):
        spec = _scenario(cfg, np.random.default_rng([3, 0, i]), cam)
        if spec.route == "drive":
            continue  # the knob is for parked targets only
        (decoy,) = spec.decoys
        assert decoy.route == spec.route and abs(decoy.along_m - spec.along_m) > 3.5  # clear of a sedan's ends
        classes = sorted(c for c, _ in labels_of(world.initialize(spec)))
        seen += classes == [0, 1]
    assert seen >= 5, f"vehicle and decoy both labelled in only {seen} views"


def test_through_trees_puts_a_tree_across_the_vehicle(world):
    cam = CameraSpec(width=320, height=240, zoom_max=6.0)
    crossed = {}
    for knob in (0.0, 1.0):
        cfg = DatasetConfig(through_trees_prob=knob, background_prob=0.0, decoy_prob=0.0)
        crossed[knob] = 0
        for i in range(16):
            spec = _scenario(cfg, np.random.default_rng([5, 0, i]), cam, world.trees)
            if spec.route == "far":
                continue  # the knob leaves the far road alone
            target = world.initialize(spec).target
            x0, y0, x1, y1 = target.box
            inside = x0 > 1 and y0 > 1 and x1 < cam.width - 1 and y1 < cam.height - 1  # not cut by the frame edge
            crossed[knob] += inside and target.visible_fraction < 0.97
    assert crossed[1.0] >= 5 and crossed[1.0] >= 3 * max(crossed[0.0], 1), crossed



def test_hard_negatives_join_the_training_split_unlabelled(world, tmp_path, monkeypatch):
    for name, score in (("fires-sure", 0.9), ("fires-unsure", 0.2)):
        monkeypatch.setitem(registry._REGISTRY, name, registry.DetectorEntry("tests.detectors.test_dataset:_WholeFrame", {"score": score}))
    out = tmp_path / "ds"
    render_dataset(DatasetConfig(out=str(out), train=2, val=1, seed=7, hard_negatives_of="fires-sure", hard_negative_views=4),
                   world=world)
    meta = json.loads((out / "dataset.json").read_text())
    mined = sorted((out / "images" / "train").glob("train_hardneg_*.jpg"))
    assert 1 <= len(mined) <= 4  # views with an object still in sight are dropped
    assert meta["counts"]["hard_negatives"] == len(mined) and meta["counts"]["images"] == 3 + len(mined)
    assert all((out / "labels" / "train" / f"{p.stem}.txt").read_text() == "" for p in mined)
    coco = json.loads((out / "coco_train.json").read_text())
    assert len(coco["images"]) == 2 + len(mined) == len({im["id"] for im in coco["images"]})
    assert meta["hard_negatives"]["detector"] == "fires-sure" and [v["score"] for v in meta["hard_negatives"]["views"]] == [0.9] * len(mined)
    assert not list((out / "images" / "val").glob("*hardneg*"))  # validation stays as drawn
    # a detector below the score mines nothing; the set is replaced whole
    render_dataset(DatasetConfig(out=str(out), train=2, val=1, seed=7, hard_negatives_of="fires-unsure", hard_negative_views=4),
                   world=world)
    assert not list((out / "images" / "train").glob("train_hardneg_*"))
    assert json.loads((out / "dataset.json").read_text())["counts"]["hard_negatives"] == 0


def test_mined_views_are_not_the_views_false_positives_counts(world):
    counted = {spec.hour for spec, _ in background_views(3, seed=0, world=world)}
    mined = {spec.hour for spec, _ in iter_background_views(3, seed=0, world=world, stream=HARD_NEGATIVE_STREAM)}
    assert counted and mined and counted.isdisjoint(mined)


def test_an_unknown_mining_detector_fails_before_anything_is_written(tmp_path):
    out = tmp_path / "ds"
    out.mkdir()
    (out / "keep.txt").write_text("earlier set")
    with pytest.raises(DetectorError, match="did you mean 'frcnn-onnx'"):
        render_dataset(DatasetConfig(out=str(out), hard_negatives_of="frcnn-onx"))
    with pytest.raises(DetectorError, match="needs --hard-negatives-of"):
        render_dataset(DatasetConfig(out=str(out), hard_negatives_weights="x.onnx"))
    assert (out / "keep.txt").read_text() == "earlier set" and not (tmp_path / "ds.partial").exists()


def test_merged_sets_keep_every_image_label_and_hard_negative(world, tmp_path, monkeypatch, capsys):
    from harness.cli import main

    monkeypatch.setitem(registry._REGISTRY, "fires-sure", registry.DetectorEntry("tests.detectors.test_dataset:_WholeFrame", {"score": 0.9}))
    a, b, out = tmp_path / "a", tmp_path / "b", tmp_path / "ab"
    render_dataset(DatasetConfig(out=str(a), train=2, val=1, seed=1, hard_negatives_of="fires-sure", hard_negative_views=2), world=world)
    render_dataset(DatasetConfig(out=str(b), train=3, val=1, seed=2, background_prob=0.0), world=world)
    main(["detectors", "merge", str(a), str(b), "--out", str(out)])
    assert "from 2 data sets" in capsys.readouterr().out
    meta_a, meta_b, meta = (json.loads((d / "dataset.json").read_text()) for d in (a, b, out))
    assert meta["counts"] == {k: meta_a["counts"].get(k, 0) + meta_b["counts"].get(k, 0) for k in meta_a["counts"] | meta_b["counts"]}
    assert meta["sources"] == [meta_a, meta_b] and meta["config"]["seed"] == [1, 2] and meta["config"]["train"] == 5
    for split in ("train", "val"):
        parts = [json.loads((d / f"coco_{split}.json").read_text()) for d in (a, b)]
        coco = json.loads((out / f"coco_{split}.json").read_text())
        assert len(coco["images"]) == sum(len(p["images"]) for p in parts) == len({im["id"] for im in coco["images"]})
        assert len(coco["annotations"]) == sum(len(p["annotations"]) for p in parts)
        for name, part in zip("ab", parts):  # each image keeps its own boxes, under its new name and id
            for im in part["images"]:
                merged = next(m for m in coco["images"] if m["file_name"] == f"images/{split}/{name}_{im['file_name'].split('/')[-1]}")
                assert (out / merged["file_name"]).read_bytes() == (tmp_path / name / im["file_name"]).read_bytes()
                boxes = lambda c, i: sorted(x["bbox"] for x in c["annotations"] if x["image_id"] == i)  # noqa: E731
                assert boxes(coco, merged["id"]) == boxes(part, im["id"])
                stem = merged["file_name"].split("/")[-1][:-4]
                assert (out / "labels" / split / f"{stem}.txt").read_text() == \
                    (tmp_path / name / "labels" / split / f"{im['file_name'].split('/')[-1][:-4]}.txt").read_text()
    assert len(list((out / "images" / "train").glob("a_train_hardneg_*"))) == meta_a["counts"]["hard_negatives"] >= 1
    assert f"path: {out.resolve()}" in (out / "data.yaml").read_text()
    from detectors.train import _dataset_size  # a card trained on the merge says how to render each source again

    assert [s["config"]["seed"] for s in _dataset_size(out)["sources"]] == [1, 2] and "sources" not in _dataset_size(a)


def test_bad_merges_are_refused_before_anything_is_written(world, tmp_path, capsys):
    from harness.cli import main

    a, other, out = tmp_path / "a", tmp_path / "other" / "a", tmp_path / "out"
    render_dataset(DatasetConfig(out=str(a), train=1, val=1, seed=1), world=world)
    out.mkdir()
    (out / "keep.txt").write_text("earlier set")
    cases = {
        "needs two or more": [str(a)],
        "is not a rendered data set": [str(a), str(tmp_path / "missing")],
        "distinct folder names": [str(a), str(other)],
    }
    for message, sources in cases.items():
        with pytest.raises(SystemExit) as e:
            main(["detectors", "merge", *sources, "--out", str(out)])
        assert e.value.code == 2 and message in " ".join(capsys.readouterr().err.split()), message
    small = tmp_path / "small"
    render_dataset(DatasetConfig(out=str(small), train=1, val=1, seed=2, width=160, height=120), world=world)
    with pytest.raises(DetectorError, match="share one image size, not 160x120, 320x240"):
        merge_datasets([a, small], out)
    with pytest.raises(DetectorError, match="is one of the data sets being merged"):
        merge_datasets([a, small], small)
    shutil.copytree(a, tmp_path / "c")
    (tmp_path / "c" / "labels" / "val" / "val_000000.txt").unlink()
    with pytest.raises(DetectorError, match="val_000000.txt is missing: that data set is incomplete"):
        merge_datasets([a, tmp_path / "c"], out)
    assert (out / "keep.txt").read_text() == "earlier set" and not (tmp_path / "out.partial").exists()
