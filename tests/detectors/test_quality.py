"""The shipped detectors on freshly rendered held-out scenes (seeds never used for training)."""

import numpy as np
import pytest

from detectors.base import VEHICLE
from detectors.registry import WEIGHTS_DIR, get_entry, make_detector
from scenes.camera import look_at_angles
from scenes.spec import CameraSpec, DecoySpec, ScenarioSpec

#: a wide-angle camera (60 degrees across at zoom 1): the only way to see vehicles smaller than the
#: default camera ever shows them, for the confidence-vs-size test
WIDE = CameraSpec(base_hfov_deg=60.0, zoom_max=16.0)

SHIPPED = [n for n in ("yolov8n-onnx", "ssdlite-onnx", "frcnn-onnx", "yolox-nano-onnx") if (WEIGHTS_DIR / get_entry(n).kwargs["weights"]).is_file()]


def _iou(a, b) -> float:
    w, h = min(a[2], b[2]) - max(a[0], b[0]), min(a[3], b[3]) - max(a[1], b[1])
    inter = max(w, 0.0) * max(h, 0.0)
    return inter / ((a[2] - a[0]) * (a[3] - a[1]) + (b[2] - b[0]) * (b[3] - b[1]) - inter)


def _vehicle_conf(det, frame):
    """The target's confidence: the best vehicle box matching its ground-truth box (IoU 0.3 or more).

    A box that merely overlaps would count a false positive spanning half the frame (SSDlite's failure
    on sky and dark views, measured on its own by ``background_false_positives``) as the target's.
    """
    d = det.detect(frame.rgb).of_class(VEHICLE)
    t = frame.target
    if t is None or len(d) == 0:
        return 0.0
    return float(max([s for b, s in zip(d.boxes, d.scores) if _iou(b, t.box) >= 0.3], default=0.0))


@pytest.fixture(scope="module")
def daylight_views(world):
    """Far targets seen small (wide-angle camera) and medium-route targets zoomed so the box is 48+ px tall."""
    small, large = [], []
    for i, vt in enumerate(["sedan", "suv", "van", "pickup", "sports", "truck"]):
        base = dict(seed=9000 + i, hour=10.0 + i, route="far", vehicle_type=vt, aim_offset_frac=0.0,
                    vehicle_color=[(0.7, 0.1, 0.1), (0.1, 0.2, 0.6), (0.85, 0.85, 0.85), (0.1, 0.4, 0.1), (0.9, 0.6, 0.05), (0.3, 0.3, 0.3)][i])
        small.append(world.initialize(ScenarioSpec(**base, initial_zoom=1.0, camera=WIDE)))
        big = world.initialize(ScenarioSpec(**{**base, "route": "medium"}, initial_zoom=3.5 if vt != "truck" else 1.25))
        assert big.target.box[3] - big.target.box[1] >= 48
        large.append(big)
    return small, large


@pytest.mark.parametrize("name", SHIPPED)
def test_confidence_rises_with_pixel_size(name, daylight_views):
    det = make_detector(name)
    small, large = daylight_views
    c_small = [_vehicle_conf(det, f) for f in small]
    c_large = [_vehicle_conf(det, f) for f in large]
    assert np.mean(c_large) > np.mean(c_small) + 0.2, (c_small, c_large)


@pytest.mark.parametrize("name", SHIPPED)
def test_median_confidence_on_large_daylight_vehicles(name, daylight_views):
    det = make_detector(name)
    c_large = [_vehicle_conf(det, f) for f in daylight_views[1]]
    assert np.median(c_large) >= 0.9, c_large


#: a known miss, kept visible: strict, so the test says so once a model passes it again
_YOLO_CUTOUT = pytest.mark.xfail(strict=True, reason=(
    "YOLOv8n with binary score targets scores the cut-out 0.92 vehicle (0.75 decoy) at 44 px, zoom 1; "
    "judged decoy alone (1.00) at 65 px, zoom 1.5. The peak-target weights passed (decoy 0.86)."))
_YOLOX_CUTOUT = pytest.mark.xfail(strict=True, reason=(
    "YOLOX-nano 945b187158ea scores the cut-out 0.80 vehicle (0.72 decoy) at 44 px, zoom 1; "
    "judged decoy alone (0.94) at 65 px, zoom 1.5. c91ecc54a75c scored it 0.56; 02e8f460f4d0 passed."))
_KNOWN_MISSES = {("yolov8n-onnx", "cutout"): _YOLO_CUTOUT, ("yolox-nano-onnx", "cutout"): _YOLOX_CUTOUT}
_DECOY_CASES = [pytest.param(name, kind, marks=[_KNOWN_MISSES[name, kind]] if (name, kind) in _KNOWN_MISSES else [])
                for name in SHIPPED for kind in ("cutout", "block")]


@pytest.mark.parametrize("name,kind", _DECOY_CASES)
def test_large_decoys_are_not_called_vehicle(world, name, kind):
    det = make_detector(name)
    pan, tilt = look_at_angles(world.ptz.position(), [41.8, 0.0, 0.9])
    scores = []
    for i, zoom in enumerate((1.0, 1.5)):  # the camera's widest view and a little closer: the decoy fills a third of it
        spec = ScenarioSpec(seed=9100 + i, hour=11.0, route="near", along_m=90.0, initial_zoom=zoom,
                            decoys=[DecoySpec(kind=kind, route="near", along_m=0.0)], initial_pan_deg=pan, initial_tilt_deg=tilt)
        f = world.initialize(spec)
        decoy = next(o for o in f.objects if o.cls == "decoy")
        d = det.detect(f.rgb).of_class(VEHICLE)
        x0, y0, x1, y1 = decoy.box
        over = [s for b, s in zip(d.boxes, d.scores) if min(b[2], x1) > max(b[0], x0) and min(b[3], y1) > max(b[1], y0)]
        scores.append(max(over, default=0.0))
    assert max(scores) < 0.5, scores


@pytest.mark.skipif("yolov8n-onnx" not in SHIPPED, reason="YOLO weights not shipped")
def test_yolo_vehicle_map50_on_held_out_scenes(world, tmp_path):
    from detectors.dataset import DatasetConfig, render_dataset
    from detectors.evaluate import evaluate, load_split

    render_dataset(DatasetConfig(out=str(tmp_path / "ds"), train=1, val=80, seed=4242), world=world)
    ev = evaluate(make_detector("yolov8n-onnx"), load_split(tmp_path / "ds", "val"))
    assert ev["map50_vehicle"] >= 0.8, ev["map50_vehicle"]


@pytest.mark.skipif("frcnn-onnx" not in SHIPPED, reason="Faster R-CNN weights not shipped")
def test_frcnn_onnx_matches_pytorch(daylight_views):
    """Same boxes and scores, also on a frame where the RPN keeps no proposal (uniform grey)."""
    onnx, torch_det = make_detector("frcnn-onnx"), make_detector("frcnn")
    frames = [np.full((240, 320, 3), 128, np.uint8)] + [f.rgb for f in daylight_views[1][:2]]
    for frame in frames:
        a, b = onnx.detect(frame), torch_det.detect(frame)
        assert len(a) == len(b)
        np.testing.assert_allclose(a.scores, b.scores, atol=1e-3)
        np.testing.assert_allclose(a.boxes, b.boxes, atol=0.5)
    assert len(onnx.detect(frames[0])) == 0 and len(onnx.detect(frames[1])) > 0
