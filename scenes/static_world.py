"""The static world: ground, roads, buildings, trees, poles, street lamps and the mast.

Built once per process. Everything is merged into one triangle mesh per
material (see :mod:`scenes.meshes`). The ground, the roads and the sidewalks form
their own entity, so the segmentation picture tells ground pixels apart from the
rest (the image-space sun shadows darken only those).

Surfaces are textured with the procedural, seeded textures of
:mod:`scenes.textures` at world scale (a fixed number of metres per repeat, see
``_TILE_M``). SAPIEN's minimal shader takes a textured material's colour from the
texture alone (``set_base_color`` no longer changes it) and its emission from the
emission texture alone (``set_emission`` no longer scales it), so weather and night
swap textures instead: :meth:`StaticWorld.set_surface` and :meth:`StaticWorld.set_night`.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from . import textures as tx
from .meshes import MeshBatch
from .routes import ROAD_HALF_LENGTH_M
from .spec import ROUTE_DISTANCES_M, CameraSpec

__all__ = ["StaticWorld", "build_static_world", "LAMP_POSITIONS", "NIGHT_LEVELS", "SURFACE_LEVELS"]

#: (x, y) of the street lamps along the near and medium roads; the world adds a point light
#: 7.5 m above each at night.
LAMP_POSITIONS = [(ROUTE_DISTANCES_M["near"] - 6.0, y) for y in (-45.0, -15.0, 15.0, 45.0)] + [
    (ROUTE_DISTANCES_M["medium"] - 6.0, y) for y in (-45.0, -15.0, 15.0, 45.0)
]
#: Brightness steps of the lit windows between day (0) and full night; each step is a
#: texture swap, made only when the step changes.
NIGHT_LEVELS = 4
#: Wetness steps of the road, ground and sidewalk textures.
SURFACE_LEVELS = 4

_FACADES = tuple(f"facade_{k}" for k in tx.FACADE_KINDS)
_FACADE_TILE_M = 3.0 * tx.FACADE_BAYS  # one repeat: FACADE_BAYS bays x FACADE_FLOORS floors of 3 m
_TILE_M = {
    "ground": 32.0,
    "road": tx.ROAD_TILE_M,
    "sidewalk": (2.5, 5.0),
    "roof": 8.0,
    "leaf0": 2.0,
    "leaf1": 2.0,
    "bark": (0.6, 2.0),
    **{k: (_FACADE_TILE_M, 3.0 * tx.FACADE_FLOORS) for k in _FACADES},
}
_ROAD_HALF_W = 4.0
_SIDEWALK = (4.0, 6.5)  # sidewalk from/to this distance from a road's centre line, metres
_KERB_H = 0.12
_ACCESS_Y, _ACCESS_HALF_W = -70.0, 3.0  # the access road from the mast runs along x


@dataclass
class StaticWorld:
    """What the world needs to know about the static scene after building it.

    :param materials: material key -> SAPIEN ``RenderMaterial``. ``road``, ``ground``
        and ``sidewalk`` are textured: change them with :meth:`set_surface`, not
        ``set_base_color`` (ignored under a texture); ``lamp`` is flat, lit by the world.
    :param ground_ids: segmentation ids of the flat ground entity (ground, roads, sidewalks).
    :param occluders: (N, 8, 3) world-space bounding-box corners of static objects that
        cast sun shadows (buildings, tree trunks).
    :param canopies: (M, 4) leaf clumps as spheres (x, y, z, r), casting round shadows.
    :param trees: (K, 2) ground positions (x, y) of the trees' trunks.
    :param texture_seed: seed of the generated textures.
    :param stats: triangles and materials (draw calls) of the static meshes.
    """

    materials: dict = field(default_factory=dict)
    ground_ids: tuple[int, ...] = ()
    occluders: np.ndarray = field(default_factory=lambda: np.zeros((0, 8, 3)))
    canopies: np.ndarray = field(default_factory=lambda: np.zeros((0, 4)))
    trees: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)))
    texture_seed: int = 0
    stats: dict = field(default_factory=dict)
    _textures: dict = field(default_factory=dict, repr=False)  # (name, variant) -> RenderTexture2D
    _night_level: int = field(default=0, repr=False)
    _surface: tuple = field(default=(0, False), repr=False)

    def texture(self, name: str, variant=0):
        """The SAPIEN texture for a generated image, created on first use and kept.

        :param name: ``road``, ``ground``, ``sidewalk``, ``roof``, ``leaf0``, ``leaf1``,
            ``bark``, ``facade_<kind>`` or ``night_<kind>`` (lit windows).
        :param variant: wetness step for surfaces, ``"snow"`` for snow cover, the
            brightness step for ``night_<kind>``.
        """
        key = (name, variant)
        if key not in self._textures:
            # nearest-texel sampling (still mipmapped) halves what a texture costs on lavapipe
            # and looks the same on facades, roads and roofs; grass, seen at grazing angles
            # from a coarse mip level, would turn to blocks, and leaves and bark are seen
            # magnified up close: those filter linearly
            smooth = name in ("ground", "leaf0", "leaf1", "bark")
            glow = name.startswith("night_")  # stored as linear values (see textures.scaled_emission)
            img = _image(name, variant, self.texture_seed)
            self._textures[key] = _render_texture(img, "linear" if smooth else "nearest", srgb=not glow)
        return self._textures[key]

    def set_night(self, night: float) -> None:
        """Light the windows for a night factor 0 (day, unlit) .. 1 (full night).

        Cheap when the step (:data:`NIGHT_LEVELS`) does not change, so call it every frame.
        """
        level = int(round(float(np.clip(night, 0.0, 1.0)) * NIGHT_LEVELS))
        if level == self._night_level:
            return
        self._night_level = level
        for kind in tx.FACADE_KINDS:
            m = self.materials[f"facade_{kind}"]
            # without a texture the shader falls back to the (black) emission factor
            m.set_emission_texture(self.texture(f"night_{kind}", level) if level else None)
            m.set_emission([0.0, 0.0, 0.0, 1.0])  # a texture change shows only after a scalar setter

    def set_surface(self, wetness: float, snow: bool = False) -> None:
        """Wet (darker, glossier) or snow-covered ground surfaces for a scenario.

        :param wetness: 0 dry .. 1 soaked (``WeatherSpec.wetness / 100``).
        :param snow: snow lies on the grass, sidewalks and roofs (the road stays clear, wet).
        """
        wetness = float(np.clip(wetness, 0.0, 1.0))
        step = int(round(wetness * SURFACE_LEVELS))
        m = self.materials
        if (step, snow) != self._surface:
            self._surface = (step, snow)
            m["road"].set_base_color_texture(self.texture("road", step))
            m["ground"].set_base_color_texture(self.texture("ground", "snow" if snow else step))
            m["sidewalk"].set_base_color_texture(self.texture("sidewalk", "snow" if snow else step))
            m["roof"].set_base_color_texture(self.texture("roof", "snow" if snow else 0))
        # after the texture swaps: SAPIEN shows a new texture only once a scalar setter ran
        m["road"].set_roughness(0.7 - 0.55 * wetness)
        m["sidewalk"].set_roughness(0.85 - 0.5 * wetness)
        m["ground"].set_roughness(0.95 - 0.3 * wetness)
        m["roof"].set_roughness(0.9)


def _image(name: str, variant, seed: int) -> np.ndarray:
    """The uint8 RGBA image behind :meth:`StaticWorld.texture`."""
    if name.startswith("night_"):
        _, emission = tx.facade(name[6:], seed)
        return tx.scaled_emission(emission, variant / NIGHT_LEVELS, linear=True)
    if name.startswith("facade_"):
        return tx.facade(name[7:], seed)[0]
    base = {
        "road": tx.road,
        "ground": tx.grass,
        "sidewalk": tx.sidewalk,
        "roof": tx.roof,
        "leaf0": tx.foliage,
        "leaf1": lambda s: tx.foliage(s + 1, hue=1.0),
        "bark": tx.bark,
    }[name](seed)
    if variant == "snow":
        return tx.snow_cover(seed) if name == "ground" else tx.snow_dusted(base, seed)
    # grass darkens less than hard surfaces when wet
    return tx.wet(base, variant / SURFACE_LEVELS * (0.6 if name == "ground" else 1.0))


def _render_texture(img: np.ndarray, filter_mode: str = "linear", srgb: bool = True):
    import sapien

    levels = int(np.log2(max(img.shape[:2]))) + 1  # a full mip chain: no shimmer when far away
    return sapien.render.RenderTexture2D(np.ascontiguousarray(img), "R8G8B8A8Unorm", levels, filter_mode, "repeat", srgb)


def _material(materials: dict, key: str, color, roughness=0.8, metallic=0.0, emission=None, texture=None):
    import sapien

    m = sapien.render.RenderMaterial(
        base_color=[*color, 1.0], roughness=roughness, metallic=metallic, emission=emission or [0, 0, 0, 0]
    )
    if texture is not None:
        m.set_base_color_texture(texture)
    materials[key] = m
    return m


def _box_corners(center, half) -> np.ndarray:
    c, h = np.asarray(center, float), np.asarray(half, float)
    return np.array([c + h * [sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)])


def _snap(v: float, step: float, lo: float) -> float:
    return max(lo, round(v / step) * step)


def build_static_world(scene, rng: np.random.Generator, camera: CameraSpec, texture_seed: int = 0) -> StaticWorld:
    """Add the static world to ``scene``.

    :param rng: places the clutter (buildings, trees); the same draws as before textures
        came in, so layouts keep their positions; details (facade kinds, extra leaf
        clumps) come from a generator spawned off it, which leaves its stream alone.
    :param camera: where the mast stands.
    :param texture_seed: seed of the generated textures.
    """
    detail = rng.spawn(1)[0]
    world = StaticWorld(texture_seed=texture_seed)
    mats = world.materials
    occluders: list[np.ndarray] = []
    canopies: list[list[float]] = []
    trees: list[list[float]] = []
    white = [1.0, 1.0, 1.0]  # textured: the minimal shader takes the colour from the texture alone
    _material(mats, "ground", white, roughness=0.95, texture=world.texture("ground"))
    _material(mats, "road", white, roughness=0.7, texture=world.texture("road"))
    _material(mats, "sidewalk", white, roughness=0.85, texture=world.texture("sidewalk"))
    _material(mats, "roof", white, roughness=0.9, texture=world.texture("roof"))
    for kind in tx.FACADE_KINDS:
        rough, metal = (0.25, 0.2) if kind == "glass" else (0.85, 0.0)
        _material(mats, f"facade_{kind}", white, roughness=rough, metallic=metal,
                  emission=[0, 0, 0, 1], texture=world.texture(f"facade_{kind}"))
    _material(mats, "leaf0", white, roughness=0.9, texture=world.texture("leaf0"))
    _material(mats, "leaf1", white, roughness=0.9, texture=world.texture("leaf1"))
    _material(mats, "bark", white, texture=world.texture("bark"))
    _material(mats, "pole", [0.45, 0.42, 0.38])
    _material(mats, "cone", [0.9, 0.35, 0.05])
    _material(mats, "lamp", [0.9, 0.9, 0.8], emission=[0, 0, 0, 0])

    flat = MeshBatch(_TILE_M)  # the ground and what lies flat on it
    flat.box("ground", [100, 0, -0.05], [700, 700, 0.05])
    L = ROAD_HALF_LENGTH_M + 60
    gap = (_ACCESS_Y - _ACCESS_HALF_W, _ACCESS_Y + _ACCESS_HALF_W)
    for x in ROUTE_DISTANCES_M.values():
        # lane paint is part of the road texture (one repeat spans the road's width)
        flat.box("road", [x, 0, 0.01], [_ROAD_HALF_W, L, 0.01], bottom=False)
        a, b = _SIDEWALK
        for side in (-1, 1):
            xc, hx = x + side * (a + b) / 2, (b - a) / 2
            tile = (-_TILE_M["sidewalk"][0] if side < 0 else _TILE_M["sidewalk"][0], _TILE_M["sidewalk"][1])
            # a gap where the access road crosses (it ends at the far road's near edge)
            cut = side < 0 or x < ROUTE_DISTANCES_M["far"]
            spans = [(-L, gap[0]), (gap[1], L)] if cut else [(-L, L)]
            for y0, y1 in spans:  # the kerb (u = 0 of the texture) faces the road on both sides
                flat.box("sidewalk", [xc, (y0 + y1) / 2, _KERB_H / 2], [hx, (y1 - y0) / 2, _KERB_H / 2],
                         tile=tile, bottom=False)
    # the access road from the mast, in pieces between the roads (overlaps would z-fight);
    # the road texture turned along x, u limited to one lane's unpainted asphalt
    edges = [0.0] + [v for x in ROUTE_DISTANCES_M.values() for v in (x - _ROAD_HALF_W, x + _ROAD_HALF_W)]
    for x0, x1 in zip(edges[0::2], edges[1::2]):
        flat.box("road", [(x0 + x1) / 2, _ACCESS_Y, 0.01], [(x1 - x0) / 2, _ACCESS_HALF_W, 0.01], swap_top_uv=True,
                 top_tile=(2 * _ACCESS_HALF_W / 0.42, tx.ROAD_TILE_M[1]), uv_offset=(0.04, 0.0), bottom=False)

    mb = MeshBatch(_TILE_M)  # everything standing on the ground
    bays, floors = tx.FACADE_BAYS, tx.FACADE_FLOORS

    def building(center, half, kind):
        # whole bays and floors at a random place in the repeat: neighbours look different
        off = (detail.integers(bays) / bays, detail.integers(floors) / floors)
        mb.box(f"facade_{kind}", center, half, top_key="roof", uv_offset=off, bottom=False)
        occluders.append(_box_corners(center, half))
        for _ in range(int(detail.integers(0, 3))):  # rooftop plant rooms and vents
            hx, hy, hz = detail.uniform(1.0, 3.5), detail.uniform(1.0, 3.5), detail.uniform(0.6, 1.6)
            cx = center[0] + detail.uniform(-1, 1) * max(half[0] - hx - 0.5, 0)
            cy = center[1] + detail.uniform(-1, 1) * max(half[1] - hy - 0.5, 0)
            mb.box("roof", [cx, cy, 2 * center[2] + hz], [hx, hy, hz], bottom=False)

    for _ in range(26):  # a skyline beyond the far road: heights in whole floors, widths in bays
        hz = _snap(rng.uniform(5, 30), 1.5, 3.0)
        center = [rng.uniform(165, 260), rng.uniform(-260, 260), hz]
        half = [_snap(rng.uniform(6, 16), 1.5, 4.5), _snap(rng.uniform(6, 16), 1.5, 4.5), hz]
        rng.integers(6)  # was the colour; kept so the layout's draws stay as they were
        kind = "glass" if hz > 16 and detail.random() < 0.6 else str(detail.choice(["concrete", "brick", "concrete"]))
        building(center, half, kind)
    for _ in range(10):  # low blocks between the medium and far roads
        hz = _snap(rng.uniform(3, 9), 1.5, 1.5)
        center = [rng.uniform(95, 125), rng.choice([-1, 1]) * rng.uniform(60, 200), hz]
        half = [_snap(rng.uniform(5, 9), 1.5, 4.5), _snap(rng.uniform(5, 12), 1.5, 4.5), hz]
        rng.integers(6)
        building(center, half, str(detail.choice(["brick", "concrete"])))
    for _ in range(40):  # trees between the roads: a trunk and a few overlapping leaf clumps
        x = rng.choice([rng.uniform(50, 72), rng.uniform(90, 130), rng.uniform(15, 33)])
        y, h = rng.uniform(-180, 180), rng.uniform(3, 7)
        r = rng.uniform(1.6, 2.8)
        leaf = f"leaf{rng.integers(4) % 2}"
        mb.cylinder("bark", [x, y, (h + 0.6) / 2], 0.2, (h + 0.6) / 2, sides=6, bottom=False, top=False)
        c = np.array([x, y, h + 1.2])
        # low-poly clumps: every triangle costs lavapipe ~0.1 us a frame, seen or not
        mb.sphere(leaf, c, 0.85 * r, rings=5, sectors=8)
        canopies.append([*c, 0.85 * r])
        for _ in range(int(detail.integers(2, 4))):
            a = detail.uniform(0, 2 * np.pi)
            d = detail.uniform(0.35, 0.55) * r
            clump = c + [d * np.cos(a), d * np.sin(a), detail.uniform(-0.25, 0.35) * r]
            radius = detail.uniform(0.5, 0.65) * r
            mb.sphere(leaf, clump, radius, rings=4, sectors=6)
            canopies.append([*clump, radius])
        occluders.append(_box_corners([x, y, (h + 0.6) / 2], [0.2, 0.2, (h + 0.6) / 2]))  # the trunk
        trees.append([x, y])
    for x in (ROUTE_DISTANCES_M["medium"] + 6, ROUTE_DISTANCES_M["far"] + 6):  # utility poles
        for y in np.arange(-165, 166, 30.0):  # offset so none stands right in front of the mast
            mb.cylinder("pole", [x, y, 4.5], 0.12, 4.5, sides=6, bottom=False)
    for x, y in LAMP_POSITIONS:  # street lamps along the near and medium roads
        mb.cylinder("pole", [x, y, 3.9], 0.1, 3.9, sides=6, bottom=False)
        mb.box("pole", [x + 0.8, y, 7.8], [0.9, 0.08, 0.06])
        mb.box("lamp", [x + 1.4, y, 7.7], [0.35, 0.18, 0.05])
    for _ in range(14):  # traffic cones by the roads
        x = rng.choice(list(ROUTE_DISTANCES_M.values())) - 5.5
        mb.box("cone", [x, rng.uniform(-120, 120), 0.35 + _KERB_H], [0.2, 0.2, 0.35], bottom=False)
    mh = camera.mount_height_m
    mx, my = camera.mount_xy_m
    mb.cylinder("pole", [mx - 0.6, my, mh / 2], 0.18, mh / 2, bottom=False)  # the mast, just behind the camera
    mb.box("pole", [mx - 0.3, my, mh - 0.2], [0.35, 0.15, 0.1])

    # drawn near to far, the ground last: hidden fragments fail the depth test before shading
    eye = [mx, my, mh]
    mb.build(scene, mats, name="static_world", near=eye)
    ground = flat.build(scene, mats, name="ground", near=eye, last=("ground",))
    world.ground_ids = (ground.per_scene_id,)
    world.occluders = np.array(occluders)
    world.canopies = np.array(canopies)
    world.trees = np.array(trees)
    world.stats = {"triangles": flat.triangle_count() + mb.triangle_count(), "materials": len(flat.keys) + len(mb.keys)}
    return world
