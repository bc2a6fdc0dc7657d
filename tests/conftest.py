"""Shared fixtures: one SAPIEN world per test session (its first frame costs seconds)."""

import os

import pytest

os.environ.setdefault("XDG_RUNTIME_DIR", "/tmp/xdg-runtime")
os.environ.setdefault("YOLO_OFFLINE", "1")
os.environ.setdefault("MPLBACKEND", "Agg")


@pytest.fixture(scope="session")
def world():
    from scenes.world import World

    w = World().build()
    yield w
    w.close()
