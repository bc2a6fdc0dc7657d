from eval.first_frames import first_frames, summary


def test_first_frames_see_the_target_and_score_it():
    rows = first_frames("distance", ["yolov8n-onnx"], episodes=2)
    assert [r.cell for r in rows] == ["far", "medium", "near"]
    by_cell = {r.cell: summary(r) for r in rows}
    for s in by_cell.values():
        assert s["in_view"] == 1.0 and 0.0 <= s["conf yolov8n-onnx"] <= 1.0
    # the camera's regime: the far target starts smaller than the near one, both above a few pixels
    assert 8 <= by_cell["far"]["height_median_px"] < by_cell["near"]["height_median_px"]


def test_first_frames_of_the_false_target_suite_look_at_the_decoy():
    rows = first_frames("false-target", ["yolov8n-onnx"], episodes=1)
    assert {r.cell: r.subject for r in rows} == {"cutout": "decoy", "block": "decoy"}
    for r in rows:
        s = summary(r)
        assert s["in_view"] == 1.0 and s["height_median_px"] >= 8  # the decoy, small at the far end
        assert s["vehicle 0.5+ yolov8n-onnx"] in (0.0, 1.0)
