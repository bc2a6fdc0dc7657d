import json

import numpy as np
import pytest

from detectors.response import CUT_BINS, HEIGHT_BINS_PX, ResponseDetector, ResponseTable, bin_index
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
    det = ResponseDetector(world, table, draws="independent")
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


def test_a_target_cut_by_the_frame_edge_draws_from_the_cut_scores_of_its_visible_fraction(tmp_path):
    table = _table({i: [0.97] for i in range(len(HEIGHT_BINS_PX) - 1)})
    table.cut_scores = {"day, clear": [[0.1], [], [0.8], [0.9]]}  # 0-25%, 25-50% (none measured), 50-75%, 75-90% in view
    assert table.samples("day, clear", 200, visible=1.0) == [0.97]
    assert table.samples("day, clear", 200, visible=0.95) == [0.97]  # whole enough: by its height
    assert table.samples("day, clear", 200, visible=0.8) == [0.9]
    assert table.samples("day, clear", 200, visible=0.6) == [0.8]
    assert table.samples("day, clear", 200, visible=0.3) == [0.1]  # the nearest measured bin, the smaller first
    again = ResponseTable.load(table.save(tmp_path / "t.json"))
    assert again.cut_scores == table.cut_scores
    d = json.loads((tmp_path / "t.json").read_text())
    d["cut_bins"] = [0.0, 0.5, 0.9]
    (tmp_path / "t.json").write_text(json.dumps(d))
    with pytest.raises(ValueError, match="cut bins"):
        ResponseTable.load(tmp_path / "t.json")


def test_with_cut_scores_the_stand_in_scores_a_target_mostly_out_of_view():
    world, cam = GeometryWorld(), CameraSpec()
    spec = random_scenario(np.random.default_rng(1), hours=(9.0, 10.0), weathers=["clear"], routes=["medium"],
                           camera=cam, aim_offset_frac=0.0)
    table = _table({i: [0.97] for i in range(len(HEIGHT_BINS_PX) - 1)})
    table.cut_scores = {"day, clear": [[0.3], [0.6], [0.8], [0.9]]}
    det = ResponseDetector(world, table)
    world.initialize(spec)
    seen = {}
    for _ in range(60):  # pan the target out of the frame: whole, then ever less of it in view, then gone
        world.step(0)
        target = world.render().target
        d = det.detect(world.frame.rgb)
        if target is None:
            assert len(d) == 0
            continue
        expected = 0.97 if target.visible_fraction >= 0.9 else table.cut_scores["day, clear"][bin_index(CUT_BINS, target.visible_fraction)][0]
        assert len(d) == 1 and d.scores[0] == pytest.approx(expected)
        seen[expected] = target.visible_fraction
    assert {0.97, 0.3} <= set(seen)  # whole at first, and still seen with under a quarter of it in view


def test_the_shipped_response_was_measured_on_the_shipped_yolov8n():
    """Retraining the in-loop detector makes the surrogate's table stale: measure it again (harness detectors response)."""
    from detectors.registry import detector_version
    from detectors.response import response_table_path

    table = ResponseTable.load(response_table_path("yolov8n-onnx"))
    assert table.detector_version == detector_version("yolov8n-onnx"), table.command
    assert len(table.scores) == 15 and table.command.startswith("harness detectors response")


def test_measuring_a_response_bins_whole_targets_by_height_and_cut_ones_by_how_much_is_in_view(world):
    from detectors.response import measure_response

    table = measure_response("yolov8n-onnx", n=3, n_far=0, n_cut=8, weathers=("clear",), lightings=("day",), world=world)
    assert list(table.scores) == list(table.cut_scores) == ["day, clear"]
    whole, cut = sum(table.scores["day, clear"], []), sum(table.cut_scores["day, clear"], [])
    assert len(whole) >= 3 and cut  # the centred views, and of the aimed-off ones some whole, some cut
    assert len(whole) + len(cut) <= 3 + 8
    assert all(0.0 <= s <= 1.0 for s in whole + cut)
    assert len(table.cut_scores["day, clear"]) == 4  # one list per bin of CUT_BINS


def test_persistent_draws_keep_a_view_as_steady_as_the_rendered_world_and_misses_in_runs():
    from detectors.response import FRAME_JITTER, frame_to_frame_change, response_table_path

    table = ResponseTable.load(response_table_path("yolov8n-onnx"))
    # YOLOv8n's score moves 0.011-0.026 between rendered frames at a fixed zoom (paper run, distance suite)
    assert 0.01 <= frame_to_frame_change(table, "persistent", FRAME_JITTER) <= 0.02
    assert frame_to_frame_change(table, "independent") > 0.05

    world, cam = GeometryWorld(), CameraSpec()
    unsure = _table({i: [0.0, 0.0, 0.3, 0.5, 0.7, 0.92, 0.95, 0.97, 0.99] for i in range(len(HEIGHT_BINS_PX) - 1)})
    per_episode = []
    for seed in range(12):
        spec = random_scenario(np.random.default_rng(seed), hours=(9.0, 10.0), weathers=["clear"], routes=["medium"],
                               camera=cam, aim_offset_frac=0.0)
        det = ResponseDetector(world, unsure)
        world.initialize(spec)
        scores = []
        for _ in range(20):
            world.step(6)
            d = det.detect(world.render().rgb)
            scores.append(float(d.scores[0]) if len(d) else 0.0)
        per_episode.append(scores)
    spreads = [len(set(s)) for s in per_episode]
    assert max(spreads) <= 3  # one episode keeps to one or two neighbouring measured scores
    assert len({s[0] for s in per_episode}) >= 4  # and episodes differ
    with pytest.raises(ValueError, match="draws"):
        ResponseDetector(world, unsure, draws="sometimes")
