from eval.first_frames import first_frames, summary


def test_first_frames_see_the_target_and_score_it():
    rows = first_frames("distance", ["yolov8n-onnx"], episodes=2)
    assert [r.cell for r in rows] == ["far", "medium", "near"]
    by_cell = {r.cell: summary(r) for r in rows}
    for s in by_cell.values():
        assert s["in_view"] == 1.0 and 0.0 <= s["conf yolov8n-onnx"] <= 1.0
    # the camera's regime: the far target starts smaller than the near one, both above a few pixels
    assert 8 <= by_cell["far"]["height_median_px"] < by_cell["near"]["height_median_px"]
