"""Procedural textures, world-scale UVs and the textured static world."""

import numpy as np
import pytest

from scenes import textures as tx
from scenes.camera import look_at_angles
from scenes.meshes import MeshBatch
from scenes.spec import CameraSpec, ScenarioSpec

# small sizes keep the generators fast; the world uses the defaults
GENERATORS = {
    "road": lambda s: tx.road.__wrapped__(s, 128, 512),
    "grass": lambda s: tx.grass.__wrapped__(s, 256),
    "snow": lambda s: tx.snow_cover.__wrapped__(s, 256),
    "sidewalk": lambda s: tx.sidewalk.__wrapped__(s, 128, 256),
    "roof": lambda s: tx.roof.__wrapped__(s, 128),
    "foliage": lambda s: tx.foliage.__wrapped__(s, 128),
    "bark": lambda s: tx.bark.__wrapped__(s, 64, 128),
    **{f"facade_{k}": (lambda k: lambda s: tx.facade.__wrapped__(k, s, 256)[0])(k) for k in tx.FACADE_KINDS},
}


@pytest.mark.parametrize("name", GENERATORS)
def test_generators_are_seeded(name):
    gen = GENERATORS[name]
    a, b, c = gen(1), gen(1), gen(2)
    assert a.dtype == np.uint8 and a.ndim == 3 and a.shape[2] == 4 and (a[..., 3] == 255).all()
    assert np.array_equal(a, b)
    assert not np.array_equal(a, c)
    assert a[..., :3].std() > 2.0  # not a flat colour


def _seam_ratio(img: np.ndarray, axis: int) -> float:
    """Mean step across the wrap-around edge over the mean step between neighbouring lines."""
    g = img[..., :3].astype(float).mean(axis=2)
    g = np.moveaxis(g, axis, 0)
    inner = np.abs(np.diff(g, axis=0)).mean()
    return float(np.abs(g[0] - g[-1]).mean() / inner)


@pytest.mark.parametrize("name", ["grass", "snow", "roof", "foliage", "bark"])
def test_tiling_textures_wrap_seamlessly(name):
    img = GENERATORS[name](3)
    for axis in (0, 1):
        assert _seam_ratio(img, axis) < 1.5, (name, axis)


@pytest.mark.parametrize("kind", tx.FACADE_KINDS)
def test_facades_wrap_like_a_floor_or_bay_boundary(kind):
    # a facade is periodic in floors and bays: the step across the tile's edge must match
    # the step across the same boundary one floor (bay) inside
    img = GENERATORS[f"facade_{kind}"](3)[..., :3].astype(float).mean(axis=2)
    period = img.shape[0] // tx.FACADE_FLOORS
    for g in (img, img.T):
        edge = np.abs(g[-1] - g[0]).mean()
        inside = np.abs(g[period - 1] - g[period]).mean()
        assert 0.5 < (edge + 1) / (inside + 1) < 2.0, kind


@pytest.mark.parametrize("name", ["road", "sidewalk"])
def test_strip_textures_wrap_along_the_road(name):
    assert _seam_ratio(GENERATORS[name](3), axis=0) < 1.5


def test_facade_has_a_window_grid_and_lit_windows_only_at_windows():
    size = 256
    albedo, emission = tx.facade.__wrapped__("concrete", 5, size)
    g = albedo[..., :3].astype(float).mean(axis=2)
    bay, floor = size // tx.FACADE_BAYS, size // tx.FACADE_FLOORS

    def autocorr(profile, lag):
        p = profile - profile.mean()
        return float((p * np.roll(p, lag)).sum() / (p * p).sum())

    cols, rows = g.mean(axis=0), g.mean(axis=1)
    assert autocorr(cols, bay) > 0.8 and autocorr(cols, bay // 2) < 0.3  # one window per bay
    assert autocorr(rows, floor) > 0.8 and autocorr(rows, floor // 2) < 0.3  # one row per floor
    lit = emission[..., :3].max(axis=2) > 0
    assert 0.02 < lit.mean() < 0.5  # a share of the windows glows, the walls stay black
    assert (g[lit] < g[~lit].mean()).mean() > 0.9  # lit texels are window glass, darker than the wall


def test_wet_and_emission_variants():
    road = tx.road(0)
    wet = tx.wet(road, 1.0)
    assert wet.shape == road.shape and wet[..., :3].mean() < 0.8 * road[..., :3].mean()
    assert tx.wet(road, 0.0) is road
    _, em = tx.facade("glass", 0)
    half = tx.scaled_emission(em, 0.5).astype(float)
    lit = em[..., 0] > 100
    assert np.allclose((half[lit, 0] / 255) ** 2.2, 0.5 * (em[lit, 0] / 255.0) ** 2.2, atol=0.02)
    lin = tx.scaled_emission(em, 0.5, linear=True).astype(float)
    assert np.allclose(lin[lit, 0] / 255, 0.5 * (em[lit, 0] / 255.0) ** 2.2, atol=0.01)
    assert tx.scaled_emission(em, 0.0)[..., :3].max() == 0


def _face(mb, key, normal):
    v, t, n, uv = mb.arrays(key)
    sel = np.all(np.isclose(n, normal), axis=1)
    return v[sel], uv[sel]


def test_box_uvs_are_world_scale():
    mb = MeshBatch({"wall": (12.0, 9.0)})
    mb.box("wall", [0, 0, 3], [6, 2, 3])
    mb2 = MeshBatch({"wall": (12.0, 9.0)})
    mb2.box("wall", [0, 0, 6], [12, 2, 6])  # twice as wide and as high
    _, uv1 = _face(mb, "wall", [0, -1, 0])
    _, uv2 = _face(mb2, "wall", [0, -1, 0])
    span1, span2 = np.ptp(uv1, axis=0), np.ptp(uv2, axis=0)
    assert np.allclose(span1, [12 / 12.0, 6 / 9.0], atol=1e-5)
    assert np.allclose(span2, 2 * span1, atol=1e-5)
    # u runs left to right seen from outside; the base sits on the image's bottom row (v -> 0 from below)
    v, uv = _face(mb, "wall", [0, -1, 0])
    assert uv[np.argmax(v[:, 0]), 0] > uv[np.argmin(v[:, 0]), 0]
    assert np.allclose(uv[v[:, 2] < 1e-6, 1] % 1.0, 0.0) and (uv[v[:, 2] > 1, 1] < 0).all()


def test_box_top_key_offset_and_old_signature():
    mb = MeshBatch({"roof": 4.0})
    mb.box("wall", [0, 0, 1], [2, 3, 1], top_key="roof", uv_offset=(0.25, 0.0), bottom=False)
    mb.box("plain", [5, 5, 5], [1, 1, 1])  # the old call: no tile sizes, no extras
    v, t, n, uv = mb.arrays("roof")
    assert len(t) == 2 and np.allclose(n, [0, 0, 1])
    assert np.allclose(np.ptp(uv, axis=0), [4 / 4.0, 6 / 4.0])
    assert np.allclose(uv.min(axis=0), [0.25, 0.0])
    v, t, n, uv = mb.arrays("wall")
    assert len(t) == 8 and (n[:, 2] == 0).all()  # four sides, no bottom
    v, t, n, uv = mb.arrays("plain")
    assert v.shape == (24, 3) and t.shape == (12, 3)
    assert t.max() < len(v) and uv.shape == (24, 2) and np.isfinite(uv).all()
    mirrored = MeshBatch()
    mirrored.box("k", [0, 0, 0], [1, 1, 1], tile=(-2.0, 2.0))
    _, uvm = _face(mirrored, "k", [0, 0, 1])
    assert np.allclose(np.sort(np.unique(uvm[:, 0].round(6))), [0.0, 1.0])


def test_cylinder_and_sphere_uvs_wrap_whole_repeats():
    mb = MeshBatch({"bark": (0.6, 2.0), "leaf": 2.0})
    mb.cylinder("bark", [0, 0, 2], 0.2, 2.0, sides=6, bottom=False, top=False)
    mb.sphere("leaf", [0, 0, 5], 2.0)
    _, t, _, uv = mb.arrays("bark")
    assert len(t) == 12 and np.isclose(uv[:, 0].max(), round(2 * np.pi * 0.2 / 0.6))
    assert np.isclose(np.ptp(uv[:, 1]), 4.0 / 2.0)
    v, t, _, uv = mb.arrays("leaf")
    assert np.isclose(uv[:, 0].max(), round(2 * np.pi * 2.0 / 2.0))
    area = np.linalg.norm(np.cross(v[t[:, 1]] - v[t[:, 0]], v[t[:, 2]] - v[t[:, 0]]), axis=1)
    assert (area > 1e-9).all()  # no zero-area triangles at the poles


def _road_patch(world, frame):
    """Grey values of pixels showing the lane between the centre line and the edge line."""
    xs, ys = np.meshgrid(np.linspace(40.5, 43.3, 25), np.linspace(27.0, 33.0, 25))
    uv = world.ptz.project(np.stack([xs.ravel(), ys.ravel(), np.full(xs.size, 0.02)], 1))
    h, w = frame.rgb.shape[:2]
    uv = uv[(uv[:, 0] >= 0) & (uv[:, 0] < w) & (uv[:, 1] >= 0) & (uv[:, 1] < h)].astype(int)
    assert len(uv) > 300
    return frame.rgb[uv[:, 1], uv[:, 0]].astype(float).mean(axis=1)


def test_noon_road_has_texture(world):
    pan, tilt = look_at_angles(world.ptz.position(), [41.9, 30.0, 0.0])
    spec = ScenarioSpec(hour=12.0, route="far", along_m=150.0, initial_zoom=2.0, initial_pan_deg=pan, initial_tilt_deg=tilt)
    textured = _road_patch(world, world.initialize(spec))
    road = world._static.materials["road"]
    tex = road.base_color_texture
    try:
        road.set_base_color_texture(None)
        road.set_roughness(road.roughness)  # SAPIEN shows a texture change after a scalar setter
        flat = _road_patch(world, world.initialize(spec))
    finally:
        road.set_base_color_texture(tex)
        road.set_roughness(road.roughness)
    assert textured.std() > 3.0 and textured.std() > 3 * flat.std(), (textured.std(), flat.std())


@pytest.fixture(scope="module")
def static_scene():
    """The static world alone in a scene of its own, with a camera on the skyline."""
    import sapien

    from scenes.static_world import build_static_world

    sapien.render.set_camera_shader_dir("minimal")
    scene = sapien.Scene()
    static = build_static_world(scene, np.random.default_rng(0), CameraSpec())
    cam = scene.add_camera("c", 160, 120, 0.35, 0.3, 3000.0)
    scene.set_ambient_light([0.05, 0.05, 0.06])

    def shot(eye, target):
        from scipy.spatial.transform import Rotation

        d = np.asarray(target, float) - eye
        yaw, pitch = np.arctan2(d[1], d[0]), -np.arcsin(d[2] / np.linalg.norm(d))
        x, y, z, w = Rotation.from_euler("ZY", [yaw, pitch]).as_quat()
        cam.entity.set_pose(sapien.Pose(eye, [w, x, y, z]))
        scene.update_render()
        cam.take_picture()
        return cam.get_picture("Color")[..., :3]

    return static, shot


def test_windows_light_only_at_night(static_scene):
    static, shot = static_scene
    eye, skyline = np.array([0.0, 0.0, 8.0]), [200.0, 0.0, 12.0]
    static.set_night(0.0)
    day = shot(eye, skyline)
    assert static.materials["facade_brick"].emission_texture is None
    static.set_night(1.0)
    night = shot(eye, skyline)
    static.set_night(0.5)
    dusk = shot(eye, skyline)
    static.set_night(0.0)
    again = shot(eye, skyline)
    assert np.array_equal(day, again)
    lit = lambda img: int((img.max(axis=2) > 0.5).sum())  # noqa: E731
    assert lit(night) > lit(dusk) > lit(day) and lit(night) > 20


def test_wet_and_snowy_surfaces(static_scene):
    static, shot = static_scene
    eye, road = np.array([0.0, 0.0, 8.0]), [41.0, 0.0, 0.0]
    static.set_surface(0.0)
    dry = shot(eye, road)
    static.set_surface(1.0)
    wet = shot(eye, road)
    static.set_surface(0.0, snow=True)
    snow = shot(eye, road)
    static.set_surface(0.0)
    assert np.array_equal(dry, shot(eye, road))
    assert wet.mean() < 0.9 * dry.mean() < 0.9 * snow.mean()
