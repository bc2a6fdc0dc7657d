"""How the data set draws its views (the rendering layout is tested in test_training)."""

import numpy as np

from detectors.dataset import DatasetConfig, _scenario, labels_of
from scenes.spec import CameraSpec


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

