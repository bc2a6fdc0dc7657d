"""Confidence-by-condition curves and the background false-positive count, on stub detectors."""

import cv2
import numpy as np

from detectors.base import Detections, Detector
from detectors.curves import Condition, background_false_positives, condition_curves, plot_condition_curves


class _Fixed(Detector):
    """Says 'vehicle' with one score over the whole frame, or nothing."""

    def __init__(self, score: float | None):
        super().__init__(0.05, "cpu")
        self.score = score

    def _detect_batch(self, frames):
        if self.score is None:
            return [Detections() for _ in frames]
        h, w = frames[0].shape[:2]
        return [Detections(np.array([[0, 0, w, h]], np.float32), np.array([self.score]), np.array([0])) for _ in frames]


def test_condition_curves_bin_every_centred_view(world, tmp_path):
    conds = (Condition("day, clear", (9.0, 15.0), "clear"), Condition("night, clear", (21.0, 23.0), "clear"))
    curves = condition_curves({"none": _Fixed(None)}, n=3, seed=1, conditions=conds, world=world)
    assert list(curves) == ["day, clear", "night, clear"]
    for by_det in curves.values():
        rows = by_det["none"]
        assert 1 <= sum(r["n"] for r in rows) <= 3  # views whose target is mostly in frame
        assert all(r["median"] == 0.0 for r in rows if r["n"])  # nothing detected counts as 0
    path = plot_condition_curves(curves, tmp_path / "c.png")
    assert path.stat().st_size > 5_000


def test_background_views_count_vehicle_boxes(world, tmp_path):
    got = background_false_positives({"always": _Fixed(0.9), "never": _Fixed(None), "unsure": _Fixed(0.3)}, n=4, seed=2,
                                     world=world, sheet_dir=tmp_path)
    views = got["always"]["views"]
    assert views >= 1 and got["always"]["with_vehicle_box"] == views and got["always"]["rate"] == 1.0
    assert got["never"]["with_vehicle_box"] == 0 and got["unsure"]["with_vehicle_box"] == 0  # below 0.5 is no box
    hit = got["always"]["hits"][0]
    assert hit["view"] == 0 and hit["score"] == 0.9 and hit["box"] == [0.0, 0.0, 320.0, 240.0]
    # a sheet of the views fired on, for the detector that fired only; 4 tiles a row
    assert [p.name for p in tmp_path.iterdir()] == ["always_false_positives.png"]
    sheet = cv2.imread(str(tmp_path / "always_false_positives.png"))
    assert sheet.shape == (240 * -(-views // 4), 320 * 4, 3)


def test_false_positive_sheet_leaves_the_frames_as_they_were(tmp_path):
    from detectors.curves import false_positive_sheet

    frames = [np.full((240, 320, 3), 40, np.uint8) for _ in range(5)]
    hits = [{"view": i, "score": 0.6, "box": [10, 10, 100, 80], "hour": 22.0, "zoom": 1.5} for i in (0, 3)]
    sheet = cv2.imread(str(false_positive_sheet(frames, hits, tmp_path / "s.png")))
    assert sheet.shape == (240, 4 * 320, 3) and sheet[:, 640:].max() == 0  # two views, two empty tiles
    assert sheet[80, 50].tolist() == [0, 0, 255]  # the box (its lower edge), red in BGR
    assert all((f == 40).all() for f in frames)
