import numpy as np
import pytest

from detectors.response import HEIGHT_BINS_PX, ResponseDetector, ResponseTable, bin_index
from scenes.geometry_world import GeometryWorld
from scenes.spec import CameraSpec, random_scenario


def _table(scores_by_bin: dict[int, list[float]], condition="day, clear") -> ResponseTable:
    per_bin = [[] for _ in range(len(HEIGHT_BINS_PX) - 1)]
    for i, scores in scores_by_bin.items():
        per_bin[i] = scores
    return ResponseTable("test", "v", {condition: per_bin})


def test_a_height_draws_from_its_bin_or_the_nearest_one_measured(tmp_path):
    table = _table({bin_index(HEIGHT_BINS_PX, 14): [0.4], bin_index(HEIGHT_BINS_PX, 30): [0.95, 0.97]})
    assert table.samples("day, clear", 14.5) == [0.4]
    assert table.samples("day, clear", 31) == [0.95, 0.97]
    assert table.samples("day, clear", 3) == [0.4]  # below every measured bin: the smallest measured
    assert table.samples("day, clear", 500) == [0.95, 0.97]
    with pytest.raises(KeyError, match="night, fog"):
        table.samples("night, fog", 20)
    again = ResponseTable.load(table.save(tmp_path / "t.json"))
    assert again.scores == table.scores and again.bins == table.bins


def test_the_stand_in_scores_the_ground_truth_box_and_misses_what_is_out_of_view():
    world, cam = GeometryWorld(), CameraSpec()
    spec = random_scenario(np.random.default_rng(1), hours=(9.0, 10.0), weathers=["clear"], routes=["medium"],
                           camera=cam, aim_offset_frac=0.0)
    table = _table({i: [0.0, 0.6, 0.9] for i in range(len(HEIGHT_BINS_PX) - 1)})
    det = ResponseDetector(world, table)
    frame = world.initialize(spec)
    first = [det.detect(frame.rgb) for _ in range(3)]
    assert all(len(d) == len(first[0]) for d in first)  # one frame, one draw: asking again gives the same answer
    scores = []
    for _ in range(40):
        world.step(6)
        d = det.detect(world.render().rgb)
        scores.append(float(d.scores[0]) if len(d) else 0.0)
        if len(d):
            assert np.allclose(d.boxes[0], world.frame.target.box)
    assert set(np.round(scores, 4)) == {0.0, 0.6, 0.9}  # float32 scores: each of the measured ones, drawn in turn
    for _ in range(60):  # pan until the target leaves the frame
        world.step(0)
    world.render()
    assert world.frame.target is None or world.frame.target.visible_fraction < 0.5
    assert len(det.detect(world.frame.rgb)) == 0


def test_the_shipped_response_was_measured_on_the_shipped_yolov8n():
    """Retraining the in-loop detector makes the surrogate's table stale: measure it again (harness detectors response)."""
    from detectors.registry import detector_version
    from detectors.response import response_table_path

    table = ResponseTable.load(response_table_path("yolov8n-onnx"))
    assert table.detector_version == detector_version("yolov8n-onnx"), table.command
    assert len(table.scores) == 15 and table.command.startswith("harness detectors response")
