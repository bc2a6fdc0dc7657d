"""The figures a candidate detector is judged by, on hand-made samples and a stub detector."""

import numpy as np

from detectors.base import Detections, Detector
from detectors.evaluate import ValSample, validation_summary


class _TwoBoxes(Detector):
    """Calls the same two boxes 'vehicle' in every frame: one sure, one with ``second`` score."""

    def __init__(self, second: float):
        super().__init__(0.05, "cpu")
        self.second = second

    def _detect_batch(self, frames):
        boxes = np.array([[10, 10, 30, 40], [100, 100, 120, 120]], np.float32)
        return [Detections(boxes, np.array([0.8, self.second]), np.array([0, 0])) for _ in frames]


def _samples():
    image = np.zeros((240, 320, 3), np.uint8)
    car_and_decoy = ValSample(image, np.array([[10, 10, 30, 40], [100, 100, 120, 120]], np.float32), np.array([0, 1]))
    empty = ValSample(image, np.zeros((0, 4), np.float32), np.zeros(0, np.int64))
    return [car_and_decoy, empty]


def test_summary_counts_decoys_and_empty_views_taken_for_vehicles():
    sure = validation_summary(_TwoBoxes(0.6), _samples())
    assert sure["objects"] == {"vehicle": 1, "decoy": 1, "background_images": 1}
    assert sure["median_confidence"] == {"16-24 px": None, "24-32 px": 0.8, "32-48 px": None, "48+ px": None}  # the car is 30 px tall
    assert sure["decoys_as_vehicle"] == 1.0 and sure["background_images_with_vehicle"] == 1.0
    unsure = validation_summary(_TwoBoxes(0.4), _samples(), score=0.5)
    assert unsure["decoys_as_vehicle"] == 0.0  # 0.4 on the decoy is under the score
    assert unsure["background_images_with_vehicle"] == 1.0  # the 0.8 box is there in the empty view too
    assert 0.0 <= unsure["map50_vehicle"] <= 1.0
