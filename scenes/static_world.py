"""The static world: ground, roads, buildings, trees, poles, street lamps and the mast.

Built once per process. Everything is merged into one triangle mesh per
material (see :mod:`scenes.meshes`). The ground and the roads form their own
entity, so the segmentation picture tells ground pixels apart from the rest
(the image-space sun shadows darken only those).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .meshes import MeshBatch
from .routes import ROAD_HALF_LENGTH_M
from .spec import ROUTE_DISTANCES_M, CameraSpec

__all__ = ["StaticWorld", "build_static_world", "LAMP_POSITIONS"]

#: (x, y) of the street lamps along the near and medium roads; the world adds a point light
#: 7.5 m above each at night.
LAMP_POSITIONS = [(ROUTE_DISTANCES_M["near"] - 6.0, y) for y in (-45.0, -15.0, 15.0, 45.0)] + [
    (ROUTE_DISTANCES_M["medium"] - 6.0, y) for y in (-45.0, -15.0, 15.0, 45.0)
]


@dataclass
class StaticWorld:
    """What the world needs to know about the static scene after building it.

    :param materials: material key -> SAPIEN ``RenderMaterial``; the world re-colours
        ``road`` and ``ground`` per scenario (wetness, snow) and lights ``lamp`` at night.
    :param ground_ids: segmentation ids of the flat ground entity (ground and roads).
    :param occluders: (N, 8, 3) world-space bounding-box corners of static objects that
        cast sun shadows (buildings, tree canopies, poles).
    """

    materials: dict = field(default_factory=dict)
    ground_ids: tuple[int, ...] = ()
    occluders: np.ndarray = field(default_factory=lambda: np.zeros((0, 8, 3)))


def _material(materials: dict, key: str, color, roughness=0.8, metallic=0.0, emission=None):
    import sapien

    m = sapien.render.RenderMaterial(
        base_color=[*color, 1.0], roughness=roughness, metallic=metallic, emission=emission or [0, 0, 0, 0]
    )
    materials[key] = m
    return m


def _box_corners(center, half) -> np.ndarray:
    c, h = np.asarray(center, float), np.asarray(half, float)
    return np.array([c + h * [sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)])


def build_static_world(scene, rng: np.random.Generator, camera: CameraSpec) -> StaticWorld:
    """Add the static world to ``scene``; ``rng`` places the clutter (buildings, trees)."""
    mats: dict = {}
    occluders: list[np.ndarray] = []
    _material(mats, "ground", [0.2, 0.28, 0.13], roughness=0.95)
    _material(mats, "road", [0.11, 0.11, 0.12], roughness=0.7)
    _material(mats, "paint", [0.85, 0.85, 0.8], roughness=0.6)
    _material(mats, "bark", [0.25, 0.17, 0.1])
    _material(mats, "pole", [0.45, 0.42, 0.38])
    _material(mats, "cone", [0.9, 0.35, 0.05])
    _material(mats, "lamp", [0.9, 0.9, 0.8], emission=[0, 0, 0, 0])
    # buildings and leaves draw their colours from small palettes: one mesh per colour
    for i, tone in enumerate(np.linspace(0.35, 0.8, 6)):
        _material(mats, f"building{i}", [tone, tone * 0.95, tone * 0.88])
    for i in range(4):
        _material(mats, f"leaf{i}", [0.08 + 0.04 * i, 0.3 + 0.05 * i, 0.08 + 0.02 * i])

    flat = MeshBatch()  # the ground and what lies flat on it
    flat.box("ground", [100, 0, -0.05], [700, 700, 0.05])
    L = ROAD_HALF_LENGTH_M + 60
    for x in ROUTE_DISTANCES_M.values():
        flat.box("road", [x, 0, 0.01], [4.0, L, 0.01])
        for y in np.arange(-L, L, 9.0):  # dashed centre line
            flat.box("paint", [x, y, 0.025], [0.08, 1.5, 0.005])
        for side in (-3.8, 3.8):  # edge lines
            flat.box("paint", [x + side, 0, 0.025], [0.06, L, 0.005])
    flat.box("road", [70, -70, 0.012], [70, 3.0, 0.01])  # access road from the mast

    mb = MeshBatch()  # everything standing on the ground
    for _ in range(26):  # a skyline beyond the far road
        hz = rng.uniform(5, 30)
        center = [rng.uniform(165, 260), rng.uniform(-260, 260), hz]
        half = [rng.uniform(6, 16), rng.uniform(6, 16), hz]
        mb.box(f"building{rng.integers(6)}", center, half)
        occluders.append(_box_corners(center, half))
    for _ in range(10):  # low blocks between the medium and far roads
        hz = rng.uniform(3, 9)
        center = [rng.uniform(95, 125), rng.choice([-1, 1]) * rng.uniform(60, 200), hz]
        half = [rng.uniform(5, 9), rng.uniform(5, 12), hz]
        mb.box(f"building{rng.integers(6)}", center, half)
        occluders.append(_box_corners(center, half))
    for _ in range(40):  # trees between the roads
        x = rng.choice([rng.uniform(50, 72), rng.uniform(90, 130), rng.uniform(15, 33)])
        y, h = rng.uniform(-180, 180), rng.uniform(3, 7)
        r = rng.uniform(1.6, 2.8)
        mb.cylinder("bark", [x, y, h / 2], 0.2, h / 2)
        mb.sphere(f"leaf{rng.integers(4)}", [x, y, h + 1.2], r)
        occluders.append(_box_corners([x, y, h + 1.2], [r * 0.8, r * 0.8, r * 0.8]))
    for x in (ROUTE_DISTANCES_M["medium"] + 6, ROUTE_DISTANCES_M["far"] + 6):  # utility poles
        for y in np.arange(-165, 166, 30.0):  # offset so none stands right in front of the mast
            mb.cylinder("pole", [x, y, 4.5], 0.12, 4.5)
    for x, y in LAMP_POSITIONS:  # street lamps along the near and medium roads
        mb.cylinder("pole", [x, y, 3.9], 0.1, 3.9)
        mb.box("pole", [x + 0.8, y, 7.8], [0.9, 0.08, 0.06])
        mb.box("lamp", [x + 1.4, y, 7.7], [0.35, 0.18, 0.05])
    for _ in range(14):  # traffic cones by the roads
        x = rng.choice(list(ROUTE_DISTANCES_M.values())) - 5.5
        mb.box("cone", [x, rng.uniform(-120, 120), 0.35], [0.2, 0.2, 0.35])
    mh = camera.mount_height_m
    mx, my = camera.mount_xy_m
    mb.cylinder("pole", [mx - 0.6, my, mh / 2], 0.18, mh / 2)  # the mast, just behind the camera
    mb.box("pole", [mx - 0.3, my, mh - 0.2], [0.35, 0.15, 0.1])

    ground = flat.build(scene, mats, name="ground")
    mb.build(scene, mats, name="static_world")
    return StaticWorld(mats, (ground.per_scene_id,), np.array(occluders))
