"""The Ray executor on a local Ray instance gives the same results as local workers."""

import pytest

ray = pytest.importorskip("ray")

from eval.runner import read_results, run_suite  # noqa: E402


def test_ray_executor_matches_local(tmp_path):
    suite = tmp_path / "mini.yaml"
    suite.write_text(
        "name: distance\ntable: table2-distance\ndetectors: [yolov8n-onnx]\npolicies: [servo]\nbaselines: [static]\n"
        "cells: [{name: near, scenario: {route: near, hour: 12.0}, distribution: {weathers: [clear]}}]\n"
        "episodes: {quick: 1, paper: 1}\nmax_steps: 15\nseed: 4\n"
    )
    run_suite(str(suite), out=tmp_path / "local", log_episodes=False)
    try:
        run_suite(str(suite), out=tmp_path / "ray", executor="ray", workers=1, log_episodes=False)
    finally:
        ray.shutdown()
    key = lambda r: r["id"]  # noqa: E731
    a = sorted(read_results(tmp_path / "local"), key=key)
    b = sorted(read_results(tmp_path / "ray"), key=key)
    assert [(r["id"], r["conf_trace"], r["R_total"]) for r in a] == [(r["id"], r["conf_trace"], r["R_total"]) for r in b]
